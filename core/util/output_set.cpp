#include "core/util/output_set.h"

#include <algorithm>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/util/atomic_file.h"
#include "core/util/clock.h"
#include "core/util/json_text.h"
#include "core/util/text.h"

namespace stun {
namespace fs = std::filesystem;

namespace {

struct Record {
  bool present = false;  // a readable record of stun's
  bool writing = false;  // its command began and did not finish
  std::string command, source, created;
  std::vector<std::string> files;
};

Record read_record(const fs::path& dir) {
  Record r;
  std::error_code ec;
  const fs::path path = dir / kOutputRecordName;
  if (!fs::is_regular_file(path, ec)) return r;
  try {
    const auto j = nlohmann::json::parse(read_text_file(path));
    if (j.value("format", "") != "stun-output") return r;
    r.command = j.value("command", "");
    r.source = j.value("source", "");
    r.created = j.value("created", "");
    r.writing = j.value("writing", false);
    for (const auto& f : j.at("files")) r.files.push_back(f.get<std::string>());
    r.present = true;
  } catch (const std::exception&) {
    r = Record{};  // damaged: as if there were none, so its files count as unrecorded
  }
  return r;
}

// Every regular file below `dir`, relative and '/'-separated, but the hidden
// ones (the record, and the temporaries of atomic writes).
std::vector<std::string> files_below(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->path().filename().string().rfind('.', 0) == 0) {
      if (it->is_directory(ec)) it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file(ec)) out.push_back(fs::relative(it->path(), dir, ec).generic_string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string some(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < 4; ++i) s += (i ? ", " : "") + shown(names[i]);
  if (names.size() > 4) s += " and " + std::to_string(names.size() - 4) + " more";
  return s;
}

bool matches_from(const std::string& p, size_t i, const std::string& n, size_t j) {
  while (i < p.size()) {
    if (p[i] == '*') {
      for (size_t k = j;; ++k) {
        if (matches_from(p, i + 1, n, k)) return true;
        if (k >= n.size() || n[k] == '/') return false;
      }
    }
    if (j >= n.size() || p[i] != n[j]) return false;
    ++i, ++j;
  }
  return j == n.size();
}

}  // namespace

bool output_name_matches(const std::string& pattern, const std::string& name) {
  return matches_from(pattern, 0, name, 0);
}

OutputFolder::OutputFolder(fs::path dir, OutputSetSpec spec, bool force)
    : dir_(std::move(dir)), spec_(std::move(spec)) {
  const Record record = read_record(dir_);
  const std::set<std::string> recorded(record.files.begin(), record.files.end());
  // A run of this command that was stopped mid-way: what it wrote is its own.
  const bool resumed = record.present && record.writing && record.command == spec_.command;
  std::vector<std::string> ours, unrecorded;
  for (const std::string& f : files_below(dir_)) {
    const bool claimed =
        std::any_of(spec_.patterns.begin(), spec_.patterns.end(),
                    [&](const std::string& p) { return output_name_matches(p, f); });
    if (recorded.count(f) || (resumed && claimed))
      ours.push_back(f);
    else if (claimed)
      unrecorded.push_back(f);
  }
  const std::string where = shown(dir_.string());
  if (!force && record.present && record.command != spec_.command && !ours.empty()) {
    throw OutputConflict(where + " holds the output of '" + shown(record.command) + "'" +
                         (record.source.empty() ? "" : " from " + shown(record.source)) +
                         (record.created.empty() ? "" : " (" + shown(record.created) + ")") + ": " +
                         std::to_string(ours.size()) + " files (" + some(ours) +
                         "); choose another folder, or --force to replace them with this " +
                         shown(spec_.command) + "'s");
  }
  if (!force && !unrecorded.empty()) {
    throw OutputConflict(
        where + " holds files named as '" + shown(spec_.command) +
        "' names its output that stun has no record of writing: " + some(unrecorded) +
        " (another run's output, or your own files); choose another folder, remove them, or "
        "--force to replace them");
  }
  previous_ = ours;
  previous_.insert(previous_.end(), unrecorded.begin(), unrecorded.end());
}

void OutputFolder::record(const std::vector<std::string>& files, bool writing) const {
  nlohmann::ordered_json j;
  j["format"] = "stun-output";
  j["version"] = 1;
  j["command"] = spec_.command;
  j["source"] = spec_.source;
  j["created"] = utc_now_iso8601();
  j["writing"] = writing;
  j["files"] = files;
  write_text_atomically(dir_ / kOutputRecordName, json_text(j, 2) + "\n");
}

void OutputFolder::begin() {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw StunError(shown(dir_.string()) + ": cannot create the folder: " + ec.message());
  record(previous_, true);
}

void OutputFolder::commit(const std::vector<fs::path>& written) {
  std::set<std::string> now;
  std::error_code ec;
  for (const fs::path& w : written) {
    const fs::path rel = w.is_absolute() ? fs::relative(w, dir_, ec) : w;
    now.insert(rel.lexically_normal().generic_string());
  }
  std::set<fs::path> parents;
  for (const std::string& f : previous_) {
    if (now.count(f)) continue;
    fs::remove(dir_ / f, ec);
    for (fs::path p = fs::path(f).parent_path(); !p.empty(); p = p.parent_path()) parents.insert(p);
  }
  // The folders the removed files leave empty, deepest first.
  for (auto it = parents.rbegin(); it != parents.rend(); ++it)
    if (fs::is_empty(dir_ / *it, ec)) fs::remove(dir_ / *it, ec);
  record(std::vector<std::string>(now.begin(), now.end()), false);
}

}  // namespace stun
