#pragma once
// A command that writes a set of files into a folder owns that set: stun
// report (index.html, the tables, figures/), stun export descriptors and
// pairs, stun gui --screenshot. Writing a new set replaces the previous one
// whole: a file the previous set had and this one does not (stun's variances
// beside teacher's descriptors, another run's figures) is removed once the
// new set is written, so a folder never mixes two runs' output.
//
// Each set is recorded in the folder's .stun-output.json (which command, from
// which run, when, which files). Before anything is written, check() refuses,
// naming it, a folder that holds
//   - the recorded output of another command (a report where descriptors are
//     to go), or
//   - files the set's names claim (its patterns) with no record of stun
//     writing them: another run's output from before the record existed, or
//     a person's own files of those names;
// unless `force`, which lets the new set replace them. Files that neither the
// record nor the patterns name are never touched. Nothing is removed when the
// command fails: the previous set stays as it was but for the files already
// replaced whole, atomically (core/util/atomic_file.h). The record says
// "writing" from begin() to commit(), so after a run of the same command was
// killed every file of the set's names counts as that command's and the
// next run replaces them without --force.

#include <filesystem>
#include <string>
#include <vector>

#include "core/util/error.h"

namespace stun {

// The name of the record in an output folder.
inline constexpr const char* kOutputRecordName = ".stun-output.json";

// Why a folder cannot take the set: another command's output or files of
// the set's names with no record. The message names the folder, what is in
// it, and the remedies (another folder, --force).
class OutputConflict : public StunError {
 public:
  using StunError::StunError;
};

struct OutputSetSpec {
  std::string command;  // "stun report", "stun export descriptors", ...
  std::string source;   // the run file the set comes from (recorded, and named in messages)
  // The names the set may have, relative to the folder, '/'-separated; '*'
  // matches any run of characters but '/': "index.html", "figures/*",
  // "database_*.npy".
  std::vector<std::string> patterns;
};

// Whether `name` (relative, '/'-separated) matches `pattern` as above.
bool output_name_matches(const std::string& pattern, const std::string& name);

class OutputFolder {
 public:
  // Reads the folder's record, if any, and the files it holds. Throws
  // OutputConflict as described above unless `force`.
  OutputFolder(std::filesystem::path dir, OutputSetSpec spec, bool force);

  const std::filesystem::path& dir() const { return dir_; }
  // The files, relative, that writing the set will replace or remove.
  const std::vector<std::string>& previous() const { return previous_; }

  // Before the first file is written: makes the folder when missing and
  // records that this command is writing into it. Throws StunError naming
  // the folder when it cannot.
  void begin();
  // After every file of the set is written: removes the previous files this
  // set did not write (and the folders that leaves empty), then records this
  // set. `written` are paths relative to the folder or absolute below it.
  void commit(const std::vector<std::filesystem::path>& written);

 private:
  void record(const std::vector<std::string>& files, bool writing) const;

  std::filesystem::path dir_;
  OutputSetSpec spec_;
  std::vector<std::string> previous_;  // recorded and claimed files now in the folder
};

}  // namespace stun
