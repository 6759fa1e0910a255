#include "core/io/msls.h"

#include <algorithm>
#include <system_error>

#include "core/io/csv.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

namespace {

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

bool is_city_dir(const fs::path& p) { return is_dir(p / "database") && is_dir(p / "query"); }

std::vector<std::string> city_dirs(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!is_dir(dir)) return out;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (is_city_dir(it->path())) out.push_back(it->path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

fs::path city_dir(const MslsLayout& layout, const std::string& city) {
  return layout.single_city ? layout.root / city : layout.root / "train_val" / city;
}

struct Side {
  std::vector<std::string> names;
  std::vector<double> east, north;
  std::vector<Attribute> attributes;
  int64_t panoramas = 0;
  bool has_sequences = false;
};

// A table whose rows describe the same images as postprocessed.csv's
// (`post`, keys in column `post_key`), in the same order: checked row by row.
CsvTable read_aligned(const fs::path& path, const CsvTable& post, size_t post_key) {
  CsvTable t = read_csv(path);
  if (t.num_rows() != post.num_rows()) {
    throw StunError(path.string() + " has " + std::to_string(t.num_rows()) + " rows but " +
                    post.file + " has " + std::to_string(post.num_rows()));
  }
  const size_t key = t.column("key");
  for (size_t i = 0; i < t.num_rows(); ++i) {
    const std::string& have = t.rows[i][key];
    const std::string& want = post.rows[i][post_key];
    if (have != want) {
      throw StunError(t.where(i, key) + " is '" + have + "', but row " + std::to_string(i + 1) +
                      " of " + post.file + " is '" + want +
                      "': the tables must list the same images in the same order");
    }
  }
  return t;
}

Side read_side(const fs::path& dir, const std::string& city, const std::string& side,
               const MslsOptions& opt) {
  const fs::path post_path = dir / "postprocessed.csv";
  std::error_code ec;
  if (!fs::exists(post_path, ec)) {
    if (fs::exists(dir / "subtask_index.csv", ec)) {
      throw StunError(post_path.string() +
                      " is missing: this is an MSLS test city, which ships without positions; "
                      "its predictions are scored by the MSLS evaluation server");
    }
    throw StunError(post_path.string() + " is missing (MSLS positions and query attributes)");
  }
  if (!is_dir(dir / "images")) throw StunError((dir / "images").string() + " is not a folder");
  const CsvTable post = read_csv(post_path);
  const size_t key = post.column("key"), east = post.column("easting"),
               north = post.column("northing");
  const auto night = post.find("night"), panel = post.find("control_panel"),
             view = post.find("view_direction");
  const size_t n = post.num_rows();

  std::vector<char> pano(n, 0);
  const fs::path raw_path = dir / "raw.csv";
  if (fs::exists(raw_path, ec)) {
    const CsvTable raw = read_aligned(raw_path, post, key);
    const size_t rp = raw.column("pano");
    for (size_t i = 0; i < n; ++i) pano[i] = raw.boolean(i, rp) ? 1 : 0;
  } else if (!opt.keep_panoramas) {
    throw StunError(raw_path.string() +
                    " is missing: it marks the panoramas, which are left out by default "
                    "(keep every image with --keep-panoramas)");
  }

  std::vector<std::string> sequence;
  const fs::path seq_path = dir / "seq_info.csv";
  Side s;
  if (fs::exists(seq_path, ec)) {
    const CsvTable seq = read_aligned(seq_path, post, key);
    const size_t ss = seq.column("sequence_key");
    sequence.resize(n);
    for (size_t i = 0; i < n; ++i) sequence[i] = seq.rows[i][ss];
    s.has_sequences = true;
  }

  using Kind = Attribute::Kind;
  Attribute a_night{"night", Kind::Number, {}, {}}, a_panel{"control_panel", Kind::Number, {}, {}},
      a_view{"view_direction", Kind::Text, {}, {}}, a_seq{"sequence", Kind::Text, {}, {}};
  for (size_t i = 0; i < n; ++i) {
    if (pano[i]) {
      ++s.panoramas;
      if (!opt.keep_panoramas) continue;
    }
    const std::string& k = post.rows[i][key];
    if (k.empty() || k.find('/') != std::string::npos || k.find("..") != std::string::npos) {
      throw StunError(post.where(i, key) + " is '" + k + "', not an image key");
    }
    s.names.push_back(city + "/" + side + "/images/" + k + ".jpg");
    s.east.push_back(post.number(i, east));
    s.north.push_back(post.number(i, north));
    if (night) a_night.numbers.push_back(post.boolean(i, *night) ? 1.0 : 0.0);
    if (panel) a_panel.numbers.push_back(post.boolean(i, *panel) ? 1.0 : 0.0);
    if (view) a_view.labels.push_back(post.rows[i][*view]);
    if (!sequence.empty()) a_seq.labels.push_back(sequence[i]);
  }
  if (night) s.attributes.push_back(std::move(a_night));
  if (view) s.attributes.push_back(std::move(a_view));
  if (panel) s.attributes.push_back(std::move(a_panel));
  if (!sequence.empty()) s.attributes.push_back(std::move(a_seq));
  if (s.names.empty()) {
    throw StunError(dir.string() + ": city '" + city + "' has no " + side + " images" +
                    (s.panoramas > 0 && !opt.keep_panoramas
                         ? " once its " + std::to_string(s.panoramas) +
                               " panoramas are left out (keep them with --keep-panoramas)"
                         : ""));
  }
  return s;
}

MatrixD positions(const Side& s) {
  MatrixD m(int64_t(s.names.size()), 2);
  for (size_t i = 0; i < s.names.size(); ++i) {
    m(int64_t(i), 0) = s.east[i];
    m(int64_t(i), 1) = s.north[i];
  }
  return m;
}

}  // namespace

bool is_msls_folder(const fs::path& path) {
  if (!is_dir(path)) return false;
  if (is_city_dir(path)) {
    std::error_code ec;
    return fs::exists(path / "query" / "postprocessed.csv", ec) ||
           fs::exists(path / "query" / "seq_info.csv", ec);
  }
  return !city_dirs(path / "train_val").empty() || !city_dirs(path / "test").empty();
}

MslsLayout scan_msls(const fs::path& path) {
  if (!is_dir(path)) throw StunError(path.string() + ": not a folder");
  MslsLayout l;
  if (is_city_dir(path)) {
    const fs::path abs = fs::absolute(path).lexically_normal();
    const fs::path city = abs.filename().empty() ? abs.parent_path() : abs;
    l.root = city.parent_path();
    l.train_val = {city.filename().string()};
    l.single_city = true;
    return l;
  }
  l.root = path;
  l.train_val = city_dirs(path / "train_val");
  l.test = city_dirs(path / "test");
  if (l.train_val.empty() && l.test.empty()) {
    throw StunError(path.string() +
                    ": not an MSLS folder (expected train_val/<city>/{database,query}/ or a "
                    "city folder holding database/ and query/)");
  }
  return l;
}

MslsCity read_msls_city(const MslsLayout& layout, const std::string& city, const MslsOptions& opt) {
  if (std::find(layout.train_val.begin(), layout.train_val.end(), city) == layout.train_val.end()) {
    if (std::find(layout.test.begin(), layout.test.end(), city) != layout.test.end()) {
      throw StunError((layout.root / "test" / city).string() +
                      ": an MSLS test city ships without positions and cannot be evaluated "
                      "here; its predictions are scored by the MSLS evaluation server");
    }
    std::string have;
    for (const auto& c : layout.train_val) have += (have.empty() ? "" : ", ") + c;
    throw StunError(layout.root.string() + ": no MSLS city '" + city +
                    "' (it has: " + (have.empty() ? "none with positions" : have) + ")");
  }
  const fs::path dir = city_dir(layout, city);
  MslsCity c;
  c.name = city;
  const Side db = read_side(dir / "database", city, "database", opt);
  const Side q = read_side(dir / "query", city, "query", opt);
  PlaceDataset& d = c.data;
  d.name = "msls";
  d.split = city;
  d.db_root = d.q_root = dir.parent_path().string();
  d.db_images = db.names;
  d.q_images = q.names;
  d.utm_db = positions(db);
  d.utm_q = positions(q);
  d.pos_dist_thr = kMslsRadius;
  d.pos_dist_sq_thr = kMslsRadius * kMslsRadius;
  d.non_triv_pos_dist_sq_thr = kMslsRadius * kMslsRadius;
  d.db_attributes = db.attributes;
  d.q_attributes = q.attributes;
  c.db_panoramas = db.panoramas;
  c.q_panoramas = q.panoramas;
  c.has_sequences = db.has_sequences && q.has_sequences;
  validate_dataset(d, dir.string());
  return c;
}

std::vector<MslsCity> read_msls(const fs::path& path, const MslsOptions& opt) {
  const MslsLayout layout = scan_msls(path);
  std::vector<std::string> cities = opt.cities.empty() ? layout.train_val : opt.cities;
  if (cities.empty()) {
    throw StunError(path.string() + ": no MSLS city with positions (train_val/ is empty; the " +
                    std::to_string(layout.test.size()) + " test cities ship without positions)");
  }
  std::vector<MslsCity> out;
  out.reserve(cities.size());
  for (const auto& c : cities) out.push_back(read_msls_city(layout, c, opt));
  return out;
}

std::vector<std::string> split_city_list(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text + ",") {
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  return out;
}

}  // namespace stun
