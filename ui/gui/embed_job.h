#pragma once
// Embedding a dataset split with one or more checkpoints into a run file,
// for the GUI's "Embed dataset..." (the same core job as `stun embed`).
// Torch-free header: the LibTorch code stays in embed_job.cpp.

#include <filesystem>
#include <vector>

#include "core/util/progress.h"

namespace stun::ui {

struct EmbedRequest {
  std::filesystem::path structure;  // *_<split>.mat; images in ../database, ../queries
  std::vector<std::filesystem::path> checkpoints;  // method name = file stem
  std::filesystem::path out;                       // run file, written atomically
};

// Runs the embedding and writes the run file. Throws StunError naming the
// file at fault; Cancelled when ctx.stop says so.
void embed_to_run_file(const EmbedRequest& request, const JobContext& ctx = {});

}  // namespace stun::ui
