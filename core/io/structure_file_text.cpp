// The structure file's text (structure_file_internal.h): MATLAB chars are
// UTF-16 code units (v7.3, and v5 as miUINT16/miUTF16) or bytes (v5
// miUTF8/miUINT8); the project keeps UTF-8 strings.

#include "core/io/structure_file_internal.h"

namespace stun::structure_file {

void append_utf8(std::string& out, uint32_t cp) {
  if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) cp = 0xFFFD;
  if (cp < 0x80) {
    out += char(cp);
  } else if (cp < 0x800) {
    out += char(0xC0 | (cp >> 6));
    out += char(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += char(0xE0 | (cp >> 12));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  } else {
    out += char(0xF0 | (cp >> 18));
    out += char(0x80 | ((cp >> 12) & 0x3F));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  }
}

std::string utf16_to_utf8(const std::vector<uint16_t>& units) {
  std::string out;
  for (size_t i = 0; i < units.size(); ++i) {
    uint32_t cp = units[i];
    const bool high = cp >= 0xD800 && cp <= 0xDBFF;
    if (high && i + 1 < units.size() && units[i + 1] >= 0xDC00 && units[i + 1] <= 0xDFFF) {
      cp = 0x10000 + ((cp - 0xD800) << 10) + (units[++i] - 0xDC00);
    }
    append_utf8(out, cp);  // a lone surrogate becomes U+FFFD
  }
  return out;
}

// Invalid UTF-8 sequences become U+FFFD.
std::vector<uint16_t> utf8_to_utf16(const std::string& text) {
  std::vector<uint16_t> out;
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char lead = s[i];
    // Continuation bytes after the lead byte; 4 marks an invalid lead byte.
    size_t extra = lead < 0x80           ? 0
                   : (lead >> 5) == 0x6  ? 1
                   : (lead >> 4) == 0xE  ? 2
                   : (lead >> 3) == 0x1E ? 3
                                         : 4;
    uint32_t cp = 0xFFFD;
    bool valid = extra < 4 && i + extra < n;
    if (valid) {
      uint32_t value = extra == 0 ? lead : lead & (0x3Fu >> extra);
      for (size_t k = 1; valid && k <= extra; ++k) {
        valid = (s[i + k] & 0xC0) == 0x80;
        value = (value << 6) | (s[i + k] & 0x3F);
      }
      if (valid) cp = value;
    }
    if (!valid) extra = 0;  // skip the bad byte alone
    if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) cp = 0xFFFD;
    if (cp >= 0x10000) {
      cp -= 0x10000;
      out.push_back(uint16_t(0xD800 + (cp >> 10)));
      out.push_back(uint16_t(0xDC00 + (cp & 0x3FF)));
    } else {
      out.push_back(uint16_t(cp));
    }
    i += extra + 1;
  }
  return out;
}

}  // namespace stun::structure_file
