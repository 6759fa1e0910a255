#include "core/train/steps.h"

#include <algorithm>

#include "core/dist/world.h"
#include "core/model/baseline_losses.h"
#include "core/model/device.h"
#include "core/util/error.h"

namespace stun {

int64_t images_per_tuple(const TupleBatchSpec& spec) {
  return 1 + spec.negatives_per_tuple + (spec.loss == TeacherLoss::kQuadruplet ? 1 : 0);
}

torch::Tensor tuple_batch_loss(PlaceNet& net, const torch::Tensor& q_images,
                               const torch::Tensor& db_images,
                               const std::vector<int64_t>& negatives, const TupleBatchSpec& spec) {
  const int64_t nb = q_images.size(0), max_neg = spec.negatives_per_tuple;
  const int64_t per = images_per_tuple(spec);
  STUN_CHECK_EQ(int64_t(negatives.size()), nb, "tuple_batch_loss: negatives for every tuple");
  STUN_CHECK_EQ(db_images.size(0), nb * per,
                "tuple_batch_loss: batch shapes do not match the tuples");
  const PlaceOutput out_q = net->forward(q_images);
  const PlaceOutput out_db = net->forward(db_images);
  const torch::Tensor mu_db = out_db.mu.view({nb, per, -1});
  const torch::Tensor pos = mu_db.select(1, 0);
  const torch::Tensor negs = mu_db.narrow(1, 1, max_neg);
  torch::Tensor mask = torch::zeros({nb, max_neg}, torch::kBool);
  for (int64_t t = 0; t < nb; ++t)
    mask.select(0, t).narrow(0, 0, std::min(negatives[size_t(t)], max_neg)).fill_(true);
  mask = to_compute(mask);  // built on the CPU: one transfer, not one kernel per tuple
  if (spec.btl) {
    const torch::Tensor var_db = out_db.s.view({nb, per, 1});
    return bayesian_triplet_loss(out_q.mu, out_q.s, pos, var_db.select(1, 0), negs,
                                 var_db.narrow(1, 1, max_neg), mask);
  }
  switch (spec.loss) {
    case TeacherLoss::kContrastive:
      return contrastive_loss(out_q.mu, pos, negs, mask, spec.margin);
    case TeacherLoss::kTriplet:
      return triplet_loss(out_q.mu, pos, negs, mask, spec.margin);
    case TeacherLoss::kQuadruplet:
      return quadruplet_loss(out_q.mu, pos, negs, mu_db.select(1, per - 1), mask, spec.margin,
                             spec.margin);
  }
  throw StunError("unknown teacher loss");
}

torch::Tensor student_batch_loss(PlaceNet& student, const torch::Tensor& images,
                                 const torch::Tensor& teacher_mu, StudentLossForm form,
                                 TeacherLoss teacher_loss) {
  const PlaceOutput o = student->forward(images);
  return student_loss(form, o.mu, teacher_mu, o.s, teacher_loss);
}

double optimizer_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss) {
  optimizer.zero_grad();
  loss.backward();
  optimizer.step();
  return loss.item<double>();
}

StepOutcome synchronised_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss,
                              bool want_stop) {
  World& world = World::get();
  if (!world.active()) return {optimizer_step(optimizer, loss), want_stop};
  optimizer.zero_grad();
  loss.backward();
  std::vector<torch::Tensor> grads;
  for (auto& group : optimizer.param_groups()) {
    for (auto& p : group.params()) {
      if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
      grads.push_back(p.grad());
    }
  }
  // The batch's loss and the stop request ride in the last bucket.
  const torch::Tensor tail =
      torch::tensor({float(loss.item<double>()), want_stop ? 1.0F : 0.0F}, torch::kFloat)
          .to(grads.empty() ? torch::kCPU : grads.back().device());
  grads.push_back(tail);
  world.allreduce_sum(grads, "the gradients' all-reduce");
  optimizer.step();
  const torch::Tensor t = tail.cpu();
  return {double(t[0].item<float>()), t[1].item<float>() > 0};
}

double share_weight(int64_t share, int64_t batch) {
  return batch > 0 ? double(share) / double(batch) : 0.0;
}

torch::Tensor empty_share_loss(const std::vector<torch::Tensor>& outputs) {
  torch::Tensor zero;
  for (const torch::Tensor& o : outputs) {
    if (!o.defined()) continue;
    const torch::Tensor term = o.sum() * 0.0;
    zero = zero.defined() ? zero + term : term;
  }
  STUN_CHECK(zero.defined(), "empty_share_loss: no output");
  return zero;
}

}  // namespace stun
