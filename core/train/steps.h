#pragma once
// One training step's arithmetic, as the trainers run it: the loss of a
// batch of tuples (teacher, MC Dropout, BTL), the loss of a batch of student
// images, and the optimizer step on a loss. The trainers call these, and
// bench/bench_train times them against PyTorch, so what is benchmarked is
// what trains.
//
// Internal to core/train: includes torch/torch.h.

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/model/losses.h"
#include "core/model/stun_net.h"

namespace stun {

struct TupleBatchSpec {
  TeacherLoss loss = TeacherLoss::kTriplet;
  double margin = 0.1;
  bool btl = false;                  // the Bayesian triplet loss on the net's variance head
  int64_t negatives_per_tuple = 10;  // N: negative slots per tuple
};

// Images per tuple in the database batch: the positive, N negative slots and,
// for the quadruplet loss, the second negative.
int64_t images_per_tuple(const TupleBatchSpec& spec);

// The batch loss of B tuples. q_images: [B, 3, H, W] on the compute device;
// db_images: [B * images_per_tuple(spec), 3, H, W], tuple by tuple;
// negatives[t]: how many of tuple t's N slots hold a real negative (the rest
// are padding, masked out of the loss).
torch::Tensor tuple_batch_loss(PlaceNet& net, const torch::Tensor& q_images,
                               const torch::Tensor& db_images,
                               const std::vector<int64_t>& negatives, const TupleBatchSpec& spec);

// The student loss of a batch of images [B, 3, H, W] against the teacher's
// embeddings of the same images [B, D], both on the compute device.
torch::Tensor student_batch_loss(PlaceNet& student, const torch::Tensor& images,
                                 const torch::Tensor& teacher_mu, StudentLossForm form,
                                 TeacherLoss teacher_loss);

// zero_grad, backward, step; returns the loss as a number.
double optimizer_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss);

// One step of a data-parallel job (core/dist/world.h), or optimizer_step in
// a single process. `loss` is this rank's share of the batch loss, weighted
// so that the shares sum to the batch's loss (share_weight); the gradients
// are summed over the ranks in buckets before the step, so every rank takes
// the same step as one process with the whole batch. `want_stop` (this
// rank was asked to stop) travels with the gradients: `stop` is true on
// every rank when any rank asked, so all stop after the same step.
struct StepOutcome {
  double loss = 0;  // the whole batch's loss
  bool stop = false;
};
StepOutcome synchronised_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss,
                              bool want_stop);

// The weight of a share of `share` items in a batch of `batch` items: a
// loss that is a mean over the share's items times this sums, over the
// ranks, to the mean over the batch.
double share_weight(int64_t share, int64_t batch);

// The loss of a rank whose share of a batch is empty: zero, but on the
// graph of the net's outputs (`outputs`, from forwards on empty batches),
// so the rank's BatchNorm collectives and gradients match the others'.
torch::Tensor empty_share_loss(const std::vector<torch::Tensor>& outputs);

}  // namespace stun
