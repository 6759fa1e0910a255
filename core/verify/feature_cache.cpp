#include "core/verify/feature_cache.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <system_error>
#include <unordered_map>

#include "core/io/hdf5_util.h"
#include "core/util/error.h"
#include "core/util/isolated.h"

// Layout (docs/formats.md, "Feature cache"): root attributes format =
// "stun-features" and version = 1; /committed, int64 [entries, sift rows,
// orb rows, pairs, settings], the rows of each table that are complete;
// tables extendible by rows:
//   settings          strings: every settings line used (features or matching)
//   image             strings: the image path of each entry
//   entry             int64 N x 8: size, mtime_ns, settings, kind (0 SIFT, 1 ORB),
//                     first feature row, feature count, width, height
//   entry_scale       float64 N: the extraction resolution over the stored image's
//   sift_points       float32 M x 2, sift_descriptors uint8 M x 128
//   orb_points        float32 M x 2, orb_descriptors  uint8 M x 32
//   pair              int64 P x 4: entry a, entry b, matching settings, inliers
// SIFT descriptors are whole numbers 0..255 as OpenCV computes them, so
// uint8 keeps them exactly at a quarter of the size.

namespace stun {
namespace fs = std::filesystem;
using namespace hdf5;

ImageStamp stamp_of(const fs::path& image) {
  ImageStamp s;
  std::error_code ec;
  if (!fs::is_regular_file(image, ec)) return s;
  const auto size = fs::file_size(image, ec);
  if (ec) return s;
  const auto t = fs::last_write_time(image, ec);
  if (ec) return s;
  s.size = int64_t(size);
  s.mtime_ns =
      int64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count());
  return s;
}

namespace {

constexpr char kFormat[] = "stun-features";
constexpr int64_t kVersion = 1;
enum Count { kEntries, kSiftRows, kOrbRows, kPairs, kSettings, kCounts };

struct Damaged : StunError {
  using StunError::StunError;
};

// One extendible table: rows x cols (cols 0 for a vector).
struct Table {
  Hid ds;
  std::string name;
  hid_t file_type = -1;
  hsize_t rows = 0, cols = 0;
};

class File {
 public:
  explicit File(std::string what) : what_(std::move(what)) {}

  [[noreturn]] void damaged(const std::string& msg) const { throw Damaged(with_detail(msg)); }
  void need(bool ok, const std::string& msg) const {
    if (!ok) throw StunError(with_detail(what_ + ": cannot write the feature cache: " + msg));
  }

  Table create(hid_t file, const std::string& name, hid_t type, hsize_t cols, hsize_t chunk) {
    Table t;
    t.name = name;
    t.file_type = type;
    t.cols = cols;
    const int rank = cols ? 2 : 1;
    const hsize_t dims[2] = {0, cols}, max[2] = {H5S_UNLIMITED, cols}, ch[2] = {chunk, cols};
    Hid space(H5Screate_simple(rank, dims, max), H5Sclose);
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    need(space && dcpl && H5Pset_chunk(dcpl.get(), rank, ch) >= 0, name);
    t.ds =
        Hid(H5Dcreate2(file, name.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
            H5Dclose);
    need(bool(t.ds), name);
    return t;
  }

  Table open(hid_t file, const std::string& name, hid_t type, hsize_t cols) const {
    Table t;
    t.name = name;
    t.file_type = type;
    t.cols = cols;
    t.ds = Hid(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!t.ds) damaged(name + " is missing");
    Hid space(H5Dget_space(t.ds.get()), H5Sclose);
    hsize_t dims[2] = {0, 0};
    const int rank = space ? H5Sget_simple_extent_ndims(space.get()) : -1;
    if (rank != (cols ? 2 : 1) || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 ||
        (cols && dims[1] != cols))
      damaged(name + " has the wrong shape");
    t.rows = dims[0];
    return t;
  }

  void append(Table& t, hid_t mem_type, hsize_t n, const void* data) const {
    if (n == 0) return;
    const hsize_t size[2] = {t.rows + n, t.cols};
    need(H5Dset_extent(t.ds.get(), size) >= 0, t.name);
    Hid fs_(H5Dget_space(t.ds.get()), H5Sclose);
    const hsize_t start[2] = {t.rows, 0}, count[2] = {n, t.cols};
    const int rank = t.cols ? 2 : 1;
    need(fs_ && H5Sselect_hyperslab(fs_.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) >= 0,
         t.name);
    Hid ms(H5Screate_simple(rank, count, nullptr), H5Sclose);
    need(ms && H5Dwrite(t.ds.get(), mem_type, ms.get(), fs_.get(), H5P_DEFAULT, data) >= 0, t.name);
    t.rows += n;
  }

  void read(const Table& t, hid_t mem_type, hsize_t first, hsize_t n, void* out) const {
    if (n == 0) return;
    if (first + n > t.rows) damaged(t.name + " is shorter than its index says");
    Hid fs_(H5Dget_space(t.ds.get()), H5Sclose);
    const hsize_t start[2] = {first, 0}, count[2] = {n, t.cols};
    const int rank = t.cols ? 2 : 1;
    if (!fs_ || H5Sselect_hyperslab(fs_.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0)
      damaged("cannot select rows of " + t.name);
    Hid ms(H5Screate_simple(rank, count, nullptr), H5Sclose);
    if (!ms || H5Dread(t.ds.get(), mem_type, ms.get(), fs_.get(), H5P_DEFAULT, out) < 0)
      damaged("cannot read " + t.name);
  }

  std::vector<std::string> read_strings(const Table& t, hid_t text, hsize_t n) const {
    std::vector<char*> p(n, nullptr);
    read(t, text, 0, n, p.data());
    std::vector<std::string> out;
    out.reserve(n);
    for (char* s : p) out.emplace_back(s ? s : "");
    const hsize_t count[1] = {n};
    Hid ms(H5Screate_simple(1, count, nullptr), H5Sclose);
    if (ms) reclaim_vlen(text, ms.get(), p.data());
    return out;
  }

  // Keeps the first n rows (a killed writer may have left more).
  void truncate(Table& t, hsize_t n) const {
    if (n > t.rows) damaged(t.name + " holds fewer rows than were committed");
    if (n == t.rows) return;
    const hsize_t size[2] = {n, t.cols};
    need(H5Dset_extent(t.ds.get(), size) >= 0, t.name);
    t.rows = n;
  }

 private:
  std::string what_;
};

struct EntryRow {
  int64_t size, mtime_ns, settings, kind, first, count, width, height;
};
static_assert(sizeof(EntryRow) == 8 * sizeof(int64_t));

struct PairKey {
  int64_t a, b, matching;
  bool operator==(const PairKey& o) const { return a == o.a && b == o.b && matching == o.matching; }
};
struct PairHash {
  size_t operator()(const PairKey& k) const {
    uint64_t h = uint64_t(k.a) * 0x9E3779B97F4A7C15ULL;
    h ^= uint64_t(k.b) + 0x7F4A7C159E3779B9ULL + (h << 6) + (h >> 2);
    h ^= uint64_t(k.matching) + (h << 6) + (h >> 2);
    return size_t(h);
  }
};

}  // namespace

struct FeatureCache::Impl {
  fs::path path;
  std::string what;
  std::vector<std::string> notes;
  File io;
  Hid file, text, committed_ds;
  Table settings_t, image_t, entry_t, scale_t, sift_p, sift_d, orb_p, orb_d, pair_t;
  // The index, committed and pending alike.
  std::vector<std::string> settings;
  std::map<std::string, int64_t> settings_id;
  std::vector<std::string> images;
  std::vector<EntryRow> rows;
  std::vector<double> scales;
  std::unordered_map<std::string, int64_t> latest;  // image + '\n' + settings -> entry
  std::unordered_map<PairKey, int, PairHash> pair_index;
  std::vector<std::array<int64_t, 4>> pairs;
  // Not yet written: entries from `written_entries`, their features, pairs.
  int64_t written_entries = 0, written_pairs = 0, written_settings = 0;
  int64_t feature_rows[2] = {0, 0};  // SIFT, ORB rows counted with pending
  std::map<int64_t, LocalFeatures> pending;

  explicit Impl(const fs::path& p) : path(p), what(p.string()), io(p.string()) {
    text = vlen_string_type(H5T_CSET_UTF8);
  }

  Table& points(int64_t kind) { return kind == 0 ? sift_p : orb_p; }
  Table& descriptors(int64_t kind) { return kind == 0 ? sift_d : orb_d; }

  void create() {
    Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    io.need(fapl && H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18) >= 0, "file");
    file = Hid(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
    io.need(bool(file), "file");
    const hid_t f = file.get();
    {
      Hid space(H5Screate(H5S_SCALAR), H5Sclose);
      Hid a(H5Acreate2(f, "format", text.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
      const char* p = kFormat;
      io.need(a && H5Awrite(a.get(), text.get(), &p) >= 0, "attribute format");
      Hid v(H5Acreate2(f, "version", H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
            H5Aclose);
      io.need(v && H5Awrite(v.get(), H5T_NATIVE_INT64, &kVersion) >= 0, "attribute version");
    }
    const hsize_t n[1] = {kCounts};
    Hid space(H5Screate_simple(1, n, nullptr), H5Sclose);
    committed_ds = Hid(H5Dcreate2(f, "committed", H5T_STD_I64LE, space.get(), H5P_DEFAULT,
                                  H5P_DEFAULT, H5P_DEFAULT),
                       H5Dclose);
    io.need(bool(committed_ds), "committed");
    settings_t = io.create(f, "settings", text.get(), 0, 64);
    image_t = io.create(f, "image", text.get(), 0, 1024);
    entry_t = io.create(f, "entry", H5T_STD_I64LE, 8, 1024);
    scale_t = io.create(f, "entry_scale", H5T_IEEE_F64LE, 0, 1024);
    sift_p = io.create(f, "sift_points", H5T_IEEE_F32LE, 2, 8192);
    sift_d = io.create(f, "sift_descriptors", H5T_STD_U8LE, 128, 2048);
    orb_p = io.create(f, "orb_points", H5T_IEEE_F32LE, 2, 8192);
    orb_d = io.create(f, "orb_descriptors", H5T_STD_U8LE, 32, 8192);
    pair_t = io.create(f, "pair", H5T_STD_I64LE, 4, 4096);
    write_counts();
  }

  void write_counts() {
    const int64_t c[kCounts] = {written_entries, int64_t(sift_p.rows), int64_t(orb_p.rows),
                                written_pairs, written_settings};
    io.need(H5Dwrite(committed_ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, c) >= 0,
            "committed");
    io.need(H5Fflush(file.get(), H5F_SCOPE_GLOBAL) >= 0, "file");
  }

  // Opens an existing cache; Damaged for anything that does not read as one.
  void open(bool write) {
    file = Hid(H5Fopen(path.c_str(), write ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!file) {
      const std::string why = hdf5::detail();
      if (why.find("lock") != std::string::npos)
        throw StunError(what + ": the feature cache is open in another process (" + why +
                        "); wait for it, or give this run another --cache");
      throw Damaged("not an HDF5 file (" + why + ")");
    }
    const hid_t f = file.get();
    {
      Hid a(H5Aopen(f, "format", H5P_DEFAULT), H5Aclose);
      char* p = nullptr;
      if (!a || H5Aread(a.get(), text.get(), &p) < 0 || !p) io.damaged("no 'format' attribute");
      const std::string format(p);
      H5free_memory(p);
      if (format != kFormat) io.damaged("its format is '" + format + "', not " + kFormat);
      Hid v(H5Aopen(f, "version", H5P_DEFAULT), H5Aclose);
      int64_t version = 0;
      if (!v || H5Aread(v.get(), H5T_NATIVE_INT64, &version) < 0 || version != kVersion)
        io.damaged("version is not " + std::to_string(kVersion));
    }
    committed_ds = Hid(H5Dopen2(f, "committed", H5P_DEFAULT), H5Dclose);
    int64_t c[kCounts] = {};
    if (!committed_ds ||
        H5Dread(committed_ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, c) < 0)
      io.damaged("cannot read /committed");
    for (int64_t v : c)
      if (v < 0) io.damaged("/committed holds a negative count");
    settings_t = io.open(f, "settings", text.get(), 0);
    image_t = io.open(f, "image", text.get(), 0);
    entry_t = io.open(f, "entry", H5T_STD_I64LE, 8);
    scale_t = io.open(f, "entry_scale", H5T_IEEE_F64LE, 0);
    sift_p = io.open(f, "sift_points", H5T_IEEE_F32LE, 2);
    sift_d = io.open(f, "sift_descriptors", H5T_STD_U8LE, 128);
    orb_p = io.open(f, "orb_points", H5T_IEEE_F32LE, 2);
    orb_d = io.open(f, "orb_descriptors", H5T_STD_U8LE, 32);
    pair_t = io.open(f, "pair", H5T_STD_I64LE, 4);
    const auto n = [&](Count i) { return hsize_t(c[i]); };
    for (auto [t, want] : {std::pair<Table*, hsize_t>{&settings_t, n(kSettings)},
                           {&image_t, n(kEntries)},
                           {&entry_t, n(kEntries)},
                           {&scale_t, n(kEntries)},
                           {&sift_p, n(kSiftRows)},
                           {&sift_d, n(kSiftRows)},
                           {&orb_p, n(kOrbRows)},
                           {&orb_d, n(kOrbRows)},
                           {&pair_t, n(kPairs)}}) {
      if (t->rows < want) io.damaged(t->name + " holds fewer rows than were committed");
      if (write) io.truncate(*t, want);
    }
    settings = io.read_strings(settings_t, text.get(), n(kSettings));
    for (size_t i = 0; i < settings.size(); ++i) settings_id[settings[i]] = int64_t(i);
    images = io.read_strings(image_t, text.get(), n(kEntries));
    rows.resize(size_t(c[kEntries]));
    io.read(entry_t, H5T_NATIVE_INT64, 0, n(kEntries), rows.data());
    scales.resize(size_t(c[kEntries]));
    io.read(scale_t, H5T_NATIVE_DOUBLE, 0, n(kEntries), scales.data());
    for (size_t i = 0; i < rows.size(); ++i) {
      const EntryRow& r = rows[i];
      const int64_t limit = r.kind == 0 ? c[kSiftRows] : c[kOrbRows];
      if (r.settings < 0 || r.settings >= c[kSettings] || (r.kind != 0 && r.kind != 1) ||
          r.first < 0 || r.count < 0 || r.first + r.count > limit || !(scales[i] > 0))
        io.damaged("entry " + std::to_string(i) + " is inconsistent");
      latest[images[i] + '\n' + settings[size_t(r.settings)]] = int64_t(i);
    }
    pairs.resize(size_t(c[kPairs]));
    io.read(pair_t, H5T_NATIVE_INT64, 0, n(kPairs), pairs.data());
    for (const auto& p : pairs) {
      if (p[0] < 0 || p[1] < 0 || p[0] >= c[kEntries] || p[1] >= c[kEntries] || p[2] < 0 ||
          p[2] >= c[kSettings] || p[3] < 0)
        io.damaged("a verified pair is inconsistent");
      pair_index[{p[0], p[1], p[2]}] = int(p[3]);
    }
    written_entries = c[kEntries];
    written_pairs = c[kPairs];
    written_settings = c[kSettings];
    feature_rows[0] = c[kSiftRows];
    feature_rows[1] = c[kOrbRows];
  }

  void reset() {
    committed_ds = Hid();
    for (Table* t :
         {&settings_t, &image_t, &entry_t, &scale_t, &sift_p, &sift_d, &orb_p, &orb_d, &pair_t})
      *t = Table();
    file = Hid();
    settings.clear();
    settings_id.clear();
    images.clear();
    rows.clear();
    scales.clear();
    latest.clear();
    pair_index.clear();
    pairs.clear();
    written_entries = written_pairs = written_settings = 0;
    feature_rows[0] = feature_rows[1] = 0;
  }

  int64_t settings_of(const std::string& s) {
    const auto it = settings_id.find(s);
    if (it != settings_id.end()) return it->second;
    settings.push_back(s);
    return settings_id[s] = int64_t(settings.size()) - 1;
  }
};

FeatureCache::FeatureCache(const fs::path& file) : impl_(std::make_unique<Impl>(file)) {
  const QuietHdf5 quiet;
  Impl& s = *impl_;
  std::error_code ec;
  if (file.has_parent_path()) fs::create_directories(file.parent_path(), ec);
  if (!fs::exists(file, ec)) {
    s.create();
    return;
  }
  try {
    // Read once in a child process: a damaged file that crashes HDF5 crashes
    // the child, not this job.
    IsolationLimits limits;
    limits.seconds = 120;
    try {
      run_isolated(
          s.what, "the HDF5 library",
          [&] {
            Impl probe(file);
            probe.open(false);
          },
          limits);
    } catch (const Damaged&) {
      throw;
    } catch (const StunError& e) {
      const std::string m = e.what();
      if (m.find("open in another process") != std::string::npos) throw;
      throw Damaged(m);
    }
    s.open(true);
  } catch (const Damaged& e) {
    s.reset();
    fs::path aside = file;
    aside += ".damaged";
    fs::rename(file, aside, ec);
    if (ec) fs::remove(file, ec);
    std::string why = e.what();
    const std::string prefix = s.what + ": ";
    if (why.rfind(prefix, 0) == 0) why = why.substr(prefix.size());
    s.notes.push_back(s.what + ": not a usable feature cache (" + why + "); " +
                      (ec ? std::string("removed") : "moved aside to " + aside.string()) +
                      ", and the features are computed afresh");
    s.create();
  }
}

FeatureCache::~FeatureCache() {
  try {
    commit();
  } catch (...) {  // NOLINT(bugprone-empty-catch): a destructor must not throw; the
                   // entries since the last commit are recomputed next time
  }
}

const fs::path& FeatureCache::path() const { return impl_->path; }
const std::vector<std::string>& FeatureCache::notes() const { return impl_->notes; }
int64_t FeatureCache::entries() const { return int64_t(impl_->rows.size()); }
int64_t FeatureCache::pairs() const { return int64_t(impl_->pairs.size()); }

int64_t FeatureCache::find(const std::string& image, const ImageStamp& stamp,
                           const std::string& settings) const {
  const Impl& s = *impl_;
  const auto it = s.latest.find(image + '\n' + settings);
  if (it == s.latest.end()) return -1;
  const EntryRow& r = s.rows[size_t(it->second)];
  return r.size == stamp.size && r.mtime_ns == stamp.mtime_ns ? it->second : -1;
}

int64_t FeatureCache::add(const std::string& image, const ImageStamp& stamp,
                          const std::string& settings, const LocalFeatures& f) {
  Impl& s = *impl_;
  const bool orb = f.descriptors.type() == CV_8U;
  STUN_CHECK(f.points.rows == f.descriptors.rows || f.descriptors.empty(),
             "FeatureCache::add: points and descriptors differ in count");
  EntryRow r{};
  r.size = stamp.size;
  r.mtime_ns = stamp.mtime_ns;
  r.settings = s.settings_of(settings);
  r.kind = orb ? 1 : 0;
  r.first = s.feature_rows[r.kind];
  r.count = f.size();
  r.width = f.width;
  r.height = f.height;
  s.feature_rows[r.kind] += r.count;
  const int64_t id = int64_t(s.rows.size());
  s.rows.push_back(r);
  s.scales.push_back(f.scale);
  s.images.push_back(image);
  s.latest[image + '\n' + settings] = id;
  s.pending[id] = f;
  return id;
}

LocalFeatures FeatureCache::load(int64_t entry) const {
  const Impl& s = *impl_;
  STUN_CHECK(entry >= 0 && entry < int64_t(s.rows.size()), "FeatureCache::load: no such entry");
  const auto p = s.pending.find(entry);
  if (p != s.pending.end()) return p->second;
  const QuietHdf5 quiet;
  const EntryRow& r = s.rows[size_t(entry)];
  LocalFeatures f;
  f.width = int(r.width);
  f.height = int(r.height);
  f.scale = s.scales[size_t(entry)];
  const int n = int(r.count);
  f.points = cv::Mat(n, 2, CV_32F);
  const int dim = r.kind == 0 ? 128 : 32;
  cv::Mat bytes(n, dim, CV_8U);
  Impl& m = const_cast<Impl&>(s);  // NOLINT(cppcoreguidelines-pro-type-const-cast): reads only
  try {
    s.io.read(m.points(r.kind), H5T_NATIVE_FLOAT, hsize_t(r.first), hsize_t(n), f.points.data);
    s.io.read(m.descriptors(r.kind), H5T_NATIVE_UINT8, hsize_t(r.first), hsize_t(n), bytes.data);
  } catch (const StunError& e) {
    throw StunError(s.what + ": the feature cache is damaged: " + e.what() +
                    " (delete it and run again)");
  }
  if (r.kind == 0)
    f.descriptors = cv::Mat(n, dim, CV_32F);  // also the type of an image without features
  if (r.kind == 0 && n > 0)
    bytes.convertTo(f.descriptors, CV_32F);
  else if (r.kind == 1)
    f.descriptors = bytes;
  return f;
}

std::optional<int> FeatureCache::find_pair(int64_t a, int64_t b,
                                           const std::string& matching) const {
  const Impl& s = *impl_;
  const auto m = s.settings_id.find(matching);
  if (m == s.settings_id.end()) return std::nullopt;
  const auto it = s.pair_index.find({a, b, m->second});
  if (it == s.pair_index.end()) return std::nullopt;
  return it->second;
}

void FeatureCache::add_pair(int64_t a, int64_t b, const std::string& matching, int inliers) {
  Impl& s = *impl_;
  const int64_t m = s.settings_of(matching);
  s.pairs.push_back({a, b, m, int64_t(inliers)});
  s.pair_index[{a, b, m}] = inliers;
}

void FeatureCache::commit() {
  Impl& s = *impl_;
  if (!s.file) return;
  const QuietHdf5 quiet;
  const int64_t ns = int64_t(s.settings.size());
  if (ns > s.written_settings) {
    std::vector<const char*> p;
    for (int64_t i = s.written_settings; i < ns; ++i) p.push_back(s.settings[size_t(i)].c_str());
    s.io.append(s.settings_t, s.text.get(), hsize_t(p.size()), p.data());
  }
  const int64_t ne = int64_t(s.rows.size());
  for (int64_t i = s.written_entries; i < ne; ++i) {
    const LocalFeatures& f = s.pending.at(i);
    const EntryRow& r = s.rows[size_t(i)];
    cv::Mat pts = f.points, bytes;
    if (pts.type() != CV_32F) pts.convertTo(pts, CV_32F);
    if (r.kind == 0) {
      f.descriptors.convertTo(bytes, CV_8U);  // whole numbers 0..255: exact
    } else {
      bytes = f.descriptors;
    }
    pts = pts.isContinuous() ? pts : pts.clone();
    bytes = bytes.isContinuous() ? bytes : bytes.clone();
    s.io.append(s.points(r.kind), H5T_NATIVE_FLOAT, hsize_t(r.count), pts.data);
    s.io.append(s.descriptors(r.kind), H5T_NATIVE_UINT8, hsize_t(r.count), bytes.data);
  }
  if (ne > s.written_entries) {
    const auto first = size_t(s.written_entries);
    std::vector<const char*> p;
    for (size_t i = first; i < size_t(ne); ++i) p.push_back(s.images[i].c_str());
    s.io.append(s.image_t, s.text.get(), hsize_t(p.size()), p.data());
    s.io.append(s.entry_t, H5T_NATIVE_INT64, hsize_t(ne) - first, &s.rows[first]);
    s.io.append(s.scale_t, H5T_NATIVE_DOUBLE, hsize_t(ne) - first, &s.scales[first]);
  }
  const int64_t np = int64_t(s.pairs.size());
  if (np > s.written_pairs) {
    s.io.append(s.pair_t, H5T_NATIVE_INT64, hsize_t(np - s.written_pairs),
                &s.pairs[size_t(s.written_pairs)]);
  }
  s.written_settings = ns;
  s.written_entries = ne;
  s.written_pairs = np;
  s.pending.clear();
  s.write_counts();
}

}  // namespace stun
