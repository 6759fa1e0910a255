#pragma once
// The zip container of a torch.save file (internal to core/torchio): the
// central directory, stored and (with zlib) deflated records, every offset
// and size checked against the file and the CRC of every record read.

#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/torchio/reader.h"

#ifdef STUN_HAVE_ZLIB
#include <zlib.h>
#endif

namespace stun::torchio {

// CRC-32 of `n` bytes (zlib's when built with it).
uint32_t crc32_of(const uint8_t* data, uint64_t n);

// Zip archive: central directory, stored and (with zlib) deflated entries.

struct ZipEntry {
  std::string name;
  uint16_t method = 0;
  uint32_t crc = 0;
  uint64_t compressed_size = 0;
  uint64_t size = 0;
  uint64_t local_offset = 0;
};

class ZipArchive {
 public:
  explicit ZipArchive(InputFile& file) : file_(file) { read_central_directory(); }

  const std::vector<ZipEntry>& entries() const { return entries_; }

  const ZipEntry* find(const std::string& name) const {
    const auto it = by_name_.find(name);
    return it == by_name_.end() ? nullptr : &entries_[it->second];
  }

  // Checks an entry's offsets and sizes against the file, so that `size` bytes
  // may be allocated for it: a stored entry is no larger than the file, a
  // deflated one no larger than deflate's best ratio allows.
  void validate(const ZipEntry& e) {
    data_offset(e);
    if (e.method == 0 && e.size != e.compressed_size)
      fail("record '" + e.name + "' is stored with compressed size " +
           std::to_string(e.compressed_size) + " != size " + std::to_string(e.size));
    if (e.method == 8 && e.size / kMaxDeflateRatio > e.compressed_size + 1024)
      fail("record '" + e.name + "' claims an implausible uncompressed size " +
           std::to_string(e.size));
  }

  // Reads an entry's uncompressed bytes into `dst` (entry.size bytes) and checks the CRC.
  void read(const ZipEntry& e, uint8_t* dst) {
    validate(e);
    const uint64_t data = data_offset(e);
    if (e.method == 0) {
      file_.read(data, dst, e.size);
    } else if (e.method == 8) {
      inflate_entry(e, data, dst);
    } else {
      fail("record '" + e.name + "' uses zip compression method " + std::to_string(e.method) +
           "; only stored and deflated records are supported");
    }
    if (crc32_of(dst, e.size) != e.crc)
      fail("record '" + e.name + "' fails its CRC check: the file is corrupted");
  }

  std::vector<uint8_t> read(const ZipEntry& e) {
    validate(e);
    std::vector<uint8_t> out(e.size);
    read(e, out.data());
    return out;
  }

 private:
  void read_central_directory() {
    const uint64_t size = file_.size();
    const uint64_t tail_size = std::min<uint64_t>(size, 22 + 0xFFFF);
    const uint64_t tail_start = size - tail_size;
    const std::vector<uint8_t> tail = file_.read(tail_start, tail_size);
    std::optional<uint64_t> eocd;
    for (uint64_t i = tail_size >= 22 ? tail_size - 22 + 1 : 0; i-- > 0;) {
      if (le32(&tail[i]) == 0x06054b50u && i + 22 + le16(&tail[i + 20]) <= tail_size) {
        eocd = i;
        break;
      }
    }
    if (!eocd)
      fail(
          "no zip end-of-central-directory record: the file is truncated or not a zip "
          "archive");
    const uint8_t* e = &tail[*eocd];
    const uint64_t eocd_pos = tail_start + *eocd;
    uint64_t count = le16(e + 10);
    uint64_t cd_size = le32(e + 12);
    uint64_t cd_offset = le32(e + 16);
    uint64_t cd_limit = eocd_pos;
    if (count == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu) {
      if (eocd_pos < 20) fail("zip64 archive without a zip64 end-of-central-directory locator");
      const std::vector<uint8_t> loc = file_.read(eocd_pos - 20, 20);
      if (le32(loc.data()) != 0x07064b50u)
        fail("zip64 archive without a zip64 end-of-central-directory locator");
      const uint64_t z64 = le64(&loc[8]);
      if (z64 > eocd_pos - 20 || eocd_pos - 20 - z64 < 56)
        fail("bad zip64 end-of-central-directory offset");
      const std::vector<uint8_t> rec = file_.read(z64, 56);
      if (le32(rec.data()) != 0x06064b50u) fail("bad zip64 end-of-central-directory record");
      count = le64(&rec[32]);
      cd_size = le64(&rec[40]);
      cd_offset = le64(&rec[48]);
      cd_limit = z64;
    } else if (le16(e + 4) != 0 || le16(e + 6) != 0) {
      fail("multi-part zip archives are not supported");
    }
    if (checked_add(cd_offset, cd_size, "central directory end") > cd_limit)
      fail("the zip central directory lies outside the file: truncated or corrupted");
    if (count > kMaxZipEntries || count > cd_size / 46)
      fail("the zip central directory claims " + std::to_string(count) +
           " entries, more than it can hold");
    cd_offset_ = cd_offset;
    const std::vector<uint8_t> cd = file_.read(cd_offset, cd_size);
    entries_.reserve(count);
    uint64_t p = 0;
    for (uint64_t i = 0; i < count; ++i) {
      if (cd_size - p < 46 || le32(&cd[p]) != 0x02014b50u)
        fail("zip central directory entry " + std::to_string(i) + " is corrupted");
      const uint8_t* c = &cd[p];
      const uint16_t flags = le16(c + 8);
      ZipEntry entry;
      entry.method = le16(c + 10);
      entry.crc = le32(c + 16);
      entry.compressed_size = le32(c + 20);
      entry.size = le32(c + 24);
      const uint64_t name_len = le16(c + 28), extra_len = le16(c + 30), comment_len = le16(c + 32);
      entry.local_offset = le32(c + 42);
      if (cd_size - p - 46 < name_len + extra_len + comment_len)
        fail("zip central directory entry " + std::to_string(i) + " is corrupted");
      entry.name.assign(reinterpret_cast<const char*>(c + 46), name_len);
      parse_zip64_extra(c + 46 + name_len, extra_len, &entry);
      if (flags & 1) fail("record '" + entry.name + "' is encrypted");
      if (entry.local_offset >= cd_offset)
        fail("record '" + entry.name + "' has a bad offset: the file is corrupted");
      p += 46 + name_len + extra_len + comment_len;
      by_name_.emplace(entry.name, entries_.size());
      entries_.push_back(std::move(entry));
    }
  }

  static void parse_zip64_extra(const uint8_t* x, uint64_t len, ZipEntry* entry) {
    uint64_t q = 0;
    while (len - q >= 4) {
      const uint16_t id = le16(x + q), n = le16(x + q + 2);
      if (len - q - 4 < n) break;
      if (id == 0x0001) {
        const uint8_t* f = x + q + 4;
        uint64_t used = 0;
        auto take = [&](uint64_t* v) {
          if (n - used < 8) fail("record '" + entry->name + "' has a truncated zip64 field");
          *v = le64(f + used);
          used += 8;
        };
        if (entry->size == 0xFFFFFFFFu) take(&entry->size);
        if (entry->compressed_size == 0xFFFFFFFFu) take(&entry->compressed_size);
        if (entry->local_offset == 0xFFFFFFFFu) take(&entry->local_offset);
      }
      q += 4 + n;
    }
  }

  uint64_t data_offset(const ZipEntry& e) {
    const std::vector<uint8_t> h = file_.read(e.local_offset, 30);
    if (le32(h.data()) != 0x04034b50u)
      fail("record '" + e.name + "' has a bad local header offset: the file is corrupted");
    const uint64_t data = e.local_offset + 30 + le16(&h[26]) + le16(&h[28]);
    if (data > cd_offset_ || e.compressed_size > cd_offset_ - data)
      fail("record '" + e.name + "' extends past the end of the data: truncated or corrupted");
    return data;
  }

  void inflate_entry(const ZipEntry& e, uint64_t data, uint8_t* dst) {
#ifdef STUN_HAVE_ZLIB
    const std::vector<uint8_t> in = file_.read(data, e.compressed_size);
    z_stream zs{};
    if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) fail("zlib initialisation failed");
    zs.next_in = const_cast<Bytef*>(in.data());
    zs.next_out = dst;
    uint64_t in_left = in.size(), out_left = e.size;
    const uint64_t chunk = uint64_t(1) << 30;
    int ret = Z_OK;
    while (ret == Z_OK) {
      if (zs.avail_in == 0 && in_left > 0) {
        zs.avail_in = uInt(std::min(in_left, chunk));
        in_left -= zs.avail_in;
      }
      if (zs.avail_out == 0 && out_left > 0) {
        zs.avail_out = uInt(std::min(out_left, chunk));
        out_left -= zs.avail_out;
      }
      ret = inflate(&zs, Z_NO_FLUSH);
    }
    const uint64_t produced = e.size - out_left - zs.avail_out;
    inflateEnd(&zs);
    if (ret != Z_STREAM_END || produced != e.size)
      fail("record '" + e.name + "' does not decompress to its declared " + std::to_string(e.size) +
           " bytes: the file is corrupted");
#else
    (void)data;
    (void)dst;
    fail("record '" + e.name +
         "' is deflate-compressed, which this build cannot read (built without zlib); "
         "torch.save writes uncompressed records");
#endif
  }

 private:
  InputFile& file_;
  std::vector<ZipEntry> entries_;
  std::unordered_map<std::string, size_t> by_name_;
  uint64_t cd_offset_ = 0;
};

}  // namespace stun::torchio
