#include "core/io/dataset_folder.h"

#include <cmath>
#include <cstdlib>
#include <set>
#include <system_error>
#include <unordered_map>

#include "core/io/csv.h"
#include "core/io/msls.h"
#include "core/io/structure_file.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

fs::path find_structure_file(const fs::path& data, const std::string& split) {
  std::error_code ec;
  fs::path dir = data;
  if (fs::is_directory(dir / "structure", ec)) dir /= "structure";
  if (!fs::is_directory(dir, ec))
    throw StunError(data.string() + ": not a folder of structure files");
  const std::string suffix = "_" + split + ".mat";
  fs::path found;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > suffix.size() &&
        n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0) {
      if (!found.empty())
        throw StunError(dir.string() + ": more than one *" + suffix + " structure file");
      found = e.path();
    }
  }
  if (ec) throw StunError(dir.string() + ": cannot list the folder: " + ec.message());
  if (found.empty()) throw StunError(dir.string() + ": no *" + suffix + " structure file");
  return found;
}

fs::path image_root_of(const fs::path& structure, const std::string& folder) {
  std::error_code ec;
  fs::path beside_structure_dir = structure.parent_path().parent_path() / folder;
  fs::path beside_file = structure.parent_path() / folder;
  // A file in structure/ takes that folder's siblings; any other file the
  // folders beside it first.
  if (structure.parent_path().filename() == "structure" &&
      fs::is_directory(beside_structure_dir, ec))
    return beside_structure_dir;
  if (fs::is_directory(beside_file, ec)) return beside_file;
  if (fs::is_directory(beside_structure_dir, ec)) return beside_structure_dir;
  throw StunError(structure.string() + ": no '" + folder + "' image folder beside it (looked in " +
                  beside_structure_dir.string() + " and " + beside_file.string() + "); give --" +
                  (folder == "database" ? "db-root" : "q-root") + " DIR");
}

fs::path image_table_of(const fs::path& structure, const std::string& side) {
  const fs::path p = structure.parent_path() / (structure.stem().string() + "_" + side + ".csv");
  std::error_code ec;
  return fs::is_regular_file(p, ec) ? p : fs::path{};
}

std::vector<Attribute> read_attribute_table(const fs::path& csv,
                                            const std::vector<std::string>& names) {
  const CsvTable t = read_csv(csv);
  const size_t image = t.column("image");
  std::unordered_map<std::string, size_t> row_of;
  for (size_t r = 0; r < t.num_rows(); ++r) row_of.emplace(t.rows[r][image], r);
  std::vector<size_t> rows;
  rows.reserve(names.size());
  for (const auto& n : names) {
    const auto it = row_of.find(n);
    if (it == row_of.end()) throw StunError(csv.string() + ": no row for image '" + n + "'");
    rows.push_back(it->second);
  }
  static const std::set<std::string> skip{"", "index", "image", "utm_east", "utm_north"};
  std::vector<Attribute> out;
  for (size_t c = 0; c < t.header.size(); ++c) {
    if (skip.count(t.header[c])) continue;
    Attribute a{t.header[c], Attribute::Kind::Number, {}, {}};
    bool numeric = true;
    for (size_t r : rows) {
      const std::string& cell = t.rows[r][c];
      char* end = nullptr;
      const double v = cell.empty() ? std::nan("") : std::strtod(cell.c_str(), &end);
      if (!cell.empty() && (end == cell.c_str() || *end != '\0')) {
        numeric = false;
        break;
      }
      a.numbers.push_back(v);
    }
    if (!numeric) {
      a.kind = Attribute::Kind::Text;
      a.numbers.clear();
      for (size_t r : rows) a.labels.push_back(t.rows[r][c]);
    }
    out.push_back(std::move(a));
  }
  return out;
}

PlaceDataset read_dataset_split(const fs::path& structure, const fs::path& db_root,
                                const fs::path& q_root) {
  PlaceDataset d = read_structure_file(structure);
  std::error_code ec;
  for (const fs::path* given : {&db_root, &q_root}) {
    if (!given->empty() && !fs::is_directory(*given, ec))
      throw StunError(given->string() + ": image folder does not exist");
  }
  d.db_root = (db_root.empty() ? image_root_of(structure, "database") : db_root).string();
  d.q_root = (q_root.empty() ? image_root_of(structure, "queries") : q_root).string();
  if (const fs::path t = image_table_of(structure, "queries"); !t.empty()) {
    d.q_attributes = read_attribute_table(t, d.q_images);
  }
  if (const fs::path t = image_table_of(structure, "database"); !t.empty()) {
    d.db_attributes = read_attribute_table(t, d.db_images);
  }
  validate_dataset(d, structure.string());
  check_image_names(d, structure.string());
  if (d.db_images.empty() || d.q_images.empty())
    throw StunError(structure.string() + ": the split has " + std::to_string(d.db_images.size()) +
                    " database images and " + std::to_string(d.q_images.size()) +
                    " queries; embedding and training need both");
  return d;
}

std::vector<std::pair<std::string, PlaceDataset>> read_dataset_source(const DatasetSource& s) {
  std::vector<std::pair<std::string, PlaceDataset>> out;
  if (is_msls_folder(s.path)) {
    if (!s.db_root.empty() || !s.q_root.empty()) {
      throw StunError(s.path.string() +
                      " is an MSLS folder, whose images are under each city: --db-root and "
                      "--q-root apply to structure files only");
    }
    MslsOptions o;
    o.cities = s.cities;
    o.keep_panoramas = s.keep_panoramas;
    for (MslsCity& c : read_msls(s.path, o)) out.emplace_back(c.name, std::move(c.data));
    return out;
  }
  if (!s.cities.empty() || s.keep_panoramas) {
    throw StunError(s.path.string() +
                    " is not an MSLS folder: --cities and --keep-panoramas apply to MSLS only");
  }
  std::error_code ec;
  if (fs::is_directory(s.path, ec)) {
    throw StunError(s.path.string() +
                    ": a folder that is neither a structure file nor an MSLS folder "
                    "(train_val/<city>/{database,query}/ or a city folder)");
  }
  out.emplace_back("", read_dataset_split(s.path, s.db_root, s.q_root));
  return out;
}

}  // namespace stun
