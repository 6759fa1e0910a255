#include "core/jobs/stage_dir.h"

#include <utility>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"

namespace stun {
namespace fs = std::filesystem;

StageDir::StageDir(fs::path dir, nlohmann::ordered_json settings)
    : dir_(std::move(dir)), settings_(std::move(settings)) {}

bool StageDir::finished() const {
  const fs::path done = dir_ / "done.json";
  if (!fs::exists(done)) return false;
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(read_text_file(done));
  } catch (const nlohmann::json::exception& e) {
    throw StunError(done.string() + ": damaged (" + e.what() +
                    "); delete it to train this stage again");
  }
  const nlohmann::ordered_json recorded =
      j.is_object() ? j.value("settings", nlohmann::ordered_json()) : nlohmann::ordered_json();
  if (recorded != settings_) {
    throw StunError(dir_.string() + " was trained with other settings (" +
                    (recorded.is_null() ? std::string("none recorded") : json_text(recorded)) +
                    ", now " + json_text(settings_) +
                    "); use another output folder or delete this one to train it again");
  }
  return true;
}

bool StageDir::resumable() const {
  return fs::exists(dir_ / "last.pt") && fs::exists(dir_ / "last.pt.json");
}

void StageDir::mark_finished(const fs::path& checkpoint, double seconds,
                             const nlohmann::ordered_json& summary) const {
  nlohmann::ordered_json j;
  j["checkpoint"] = fs::absolute(checkpoint).string();
  j["seconds"] = seconds;
  j["settings"] = settings_;
  for (const auto& [k, v] : summary.items()) j[k] = v;
  write_text_atomically(dir_ / "done.json", json_text(j, 2) + "\n");
}

}  // namespace stun
