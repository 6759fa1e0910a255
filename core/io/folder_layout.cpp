#include "core/io/folder_layout.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <string_view>
#include <vector>

#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

// Locale-independent (unlike strtod, which a Qt front end's locale changes).
bool parse_double(std::string_view text, double& value) {
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(value);
}

bool is_image(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

// Hidden files and folders (.DS_Store, .git, our own atomic-write temporaries)
// are not part of a dataset.
bool is_hidden(const fs::path& p) {
  const std::string name = p.filename().string();
  return !name.empty() && name[0] == '.';
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

// An absolute path without a trailing separator, so filename() is its name.
fs::path clean(const fs::path& p) {
  std::error_code ec;
  fs::path out = fs::absolute(p, ec).lexically_normal();
  if (ec) out = p.lexically_normal();
  if (out.filename().empty() && out.has_parent_path()) out = out.parent_path();
  return out;
}

std::string available_splits(const fs::path& images) {
  std::vector<std::string> splits;
  std::error_code ec;
  for (fs::directory_iterator it(images, ec), end; !ec && it != end; it.increment(ec)) {
    if (is_dir(it->path()) && !is_hidden(it->path())) {
      splits.push_back(it->path().filename().string());
    }
  }
  std::sort(splits.begin(), splits.end());
  std::string out;
  for (const std::string& s : splits) out += (out.empty() ? "" : ", ") + s;
  return out.empty() ? "none" : out;
}

bool is_split_folder(const fs::path& p) { return is_dir(p / "database") && is_dir(p / "queries"); }

struct SplitFolder {
  fs::path dir;  // holds database/ and queries/
  std::string name;
  std::string split;
};

// Finds the folder with database/ and queries/: <root>/images/<split>, or
// root itself.
SplitFolder locate_split(const fs::path& given_root, const std::string& split) {
  const fs::path root = clean(given_root);
  if (!is_dir(root)) throw StunError(given_root.string() + ": folder does not exist");
  const fs::path images = root / "images";
  if (is_dir(images) && !is_split_folder(root)) {
    if (split.empty()) {
      throw StunError(root.string() + ": a dataset root; pass a split (available: " +
                      available_splits(images) + ")");
    }
    if (!is_split_folder(images / split)) {
      throw StunError((images / split).string() +
                      ": no such split with database/ and queries/ (available: " +
                      available_splits(images) + ")");
    }
    return {images / split, root.filename().string(), split};
  }
  if (!is_split_folder(root)) {
    throw StunError(root.string() +
                    ": neither a dataset root (images/<split>/database, images/<split>/queries)"
                    " nor a split folder (database/, queries/)");
  }
  // A split folder inside <dataset>/images/ is named after the dataset.
  const fs::path parent = root.parent_path();
  const bool in_images = parent.filename() == "images" && parent.has_parent_path();
  const std::string name = (in_images ? parent.parent_path() : root).filename().string();
  return {root, name, split.empty() ? root.filename().string() : split};
}

// Image paths under `folder`, relative to it and sorted. Any other file, or an
// image whose name does not carry a position, is an error naming it.
std::vector<std::string> list_images(const fs::path& folder) {
  std::vector<std::string> names;
  std::error_code ec;
  fs::recursive_directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec);
  for (fs::recursive_directory_iterator end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    if (is_hidden(p)) {
      if (is_dir(p)) it.disable_recursion_pending();
      continue;
    }
    std::error_code type_ec;
    if (!fs::is_regular_file(p, type_ec)) continue;  // folders, sockets, broken links
    if (!is_image(p)) {
      throw StunError(p.string() + ": not an image (expected .jpg, .jpeg or .png)");
    }
    double east = 0, north = 0;
    if (!parse_utm_from_name(p.filename().string(), east, north)) {
      throw StunError(p.string() + ": file name does not start with @<utm_east>@<utm_north>@");
    }
    names.push_back(p.lexically_relative(folder).generic_string());
  }
  if (ec) throw StunError(folder.string() + ": cannot list: " + ec.message());
  if (names.empty()) throw StunError(folder.string() + ": no images (.jpg, .jpeg, .png)");
  std::sort(names.begin(), names.end());
  return names;
}

MatrixD positions_of(const std::vector<std::string>& names) {
  MatrixD utm(int64_t(names.size()), 2);
  for (size_t i = 0; i < names.size(); ++i) {
    // Names were checked by list_images.
    parse_utm_from_name(fs::path(names[i]).filename().string(), utm(int64_t(i), 0),
                        utm(int64_t(i), 1));
  }
  return utm;
}

}  // namespace

bool parse_utm_from_name(const std::string& filename, double& east, double& north) {
  std::string_view name = filename;
  const size_t slash = name.find_last_of('/');
  if (slash != std::string_view::npos) name.remove_prefix(slash + 1);
  if (name.empty() || name[0] != '@') return false;
  const size_t second = name.find('@', 1);
  if (second == std::string_view::npos) return false;
  const size_t third = name.find('@', second + 1);
  if (third == std::string_view::npos) return false;
  double e = 0, n = 0;
  if (!parse_double(name.substr(1, second - 1), e) ||
      !parse_double(name.substr(second + 1, third - second - 1), n)) {
    return false;
  }
  east = e;
  north = n;
  return true;
}

PlaceDataset read_folder_layout(const fs::path& root, const std::string& split) {
  const SplitFolder folder = locate_split(root, split);
  PlaceDataset d;
  d.name = folder.name;
  d.split = folder.split;
  d.db_root = (folder.dir / "database").string();
  d.q_root = (folder.dir / "queries").string();
  d.db_images = list_images(d.db_root);
  d.q_images = list_images(d.q_root);
  d.utm_db = positions_of(d.db_images);
  d.utm_q = positions_of(d.q_images);
  validate_dataset(d, folder.dir.string());
  return d;
}

}  // namespace stun
