#pragma once
// One stage of a multi-stage job (`stun demo`, `stun experiment`): a folder
// that a training run fills, finished when done.json is there. done.json
// records the settings the stage was trained with; a finished stage is
// reused only when they equal the settings asked for now, and one trained
// with other (or unrecorded) settings is an error naming the folder, never
// a silent reuse.
//
// No torch, no Qt.

#include <filesystem>

#include <nlohmann/json.hpp>

namespace stun {

class StageDir {
 public:
  StageDir(std::filesystem::path dir, nlohmann::ordered_json settings);

  const std::filesystem::path& dir() const { return dir_; }
  const nlohmann::ordered_json& settings() const { return settings_; }

  // Whether a finished stage with these settings is there. Throws StunError
  // naming the folder when done.json is damaged or records other settings.
  bool finished() const;
  // Whether an interrupted run left a checkpoint to resume from (last.pt and
  // its sidecar).
  bool resumable() const;
  // Writes done.json (atomically): the checkpoint, seconds, the settings and
  // `summary`'s fields.
  void mark_finished(const std::filesystem::path& checkpoint, double seconds,
                     const nlohmann::ordered_json& summary = {}) const;

 private:
  std::filesystem::path dir_;
  nlohmann::ordered_json settings_;
};

}  // namespace stun
