#include "core/io/dataset_folder.h"

#include <system_error>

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
  const fs::path beside_structure_dir = structure.parent_path().parent_path() / folder;
  const fs::path beside_file = structure.parent_path() / folder;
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
  return d;
}

}  // namespace stun
