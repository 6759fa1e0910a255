#include "core/model/losses.h"

#include "core/util/error.h"

namespace stun {

std::string to_string(TeacherLoss loss) {
  switch (loss) {
    case TeacherLoss::kContrastive:
      return "contrastive";
    case TeacherLoss::kTriplet:
      return "triplet";
    case TeacherLoss::kQuadruplet:
      return "quadruplet";
  }
  STUN_CHECK(false, "unknown TeacherLoss");
}

TeacherLoss teacher_loss_from_string(const std::string& name) {
  for (TeacherLoss l : {TeacherLoss::kContrastive, TeacherLoss::kTriplet, TeacherLoss::kQuadruplet})
    if (to_string(l) == name) return l;
  throw StunError("unknown loss '" + name + "' (expected contrastive, triplet or quadruplet)");
}

double default_margin(TeacherLoss loss) { return loss == TeacherLoss::kContrastive ? 0.4 : 0.1; }

std::string to_string(StudentLossForm form) {
  return form == StudentLossForm::kReference ? "reference" : "gaussian-nll";
}

StudentLossForm student_loss_form_from_string(const std::string& name) {
  if (name == "reference") return StudentLossForm::kReference;
  if (name == "gaussian-nll") return StudentLossForm::kGaussianNll;
  throw StunError("unknown student loss '" + name + "' (expected reference or gaussian-nll)");
}

namespace {

constexpr double kDistanceEps = 1e-6;  // torch.nn.functional.pairwise_distance's default

// ||x - y + eps||_2 over the last dimension (broadcasting).
torch::Tensor distance(const torch::Tensor& x, const torch::Tensor& y) {
  return (x - y + kDistanceEps).norm(2, -1);
}

void check_tuple_shapes(const torch::Tensor& a, const torch::Tensor& p, const torch::Tensor& n,
                        const torch::Tensor& mask) {
  STUN_CHECK_EQ(a.dim(), 2, "the anchor must be [B, D]");
  STUN_CHECK_EQ(p.sizes(), a.sizes(), "anchor and positive must both be [B, D]");
  STUN_CHECK_EQ(n.dim(), 3, "negatives must be [B, N, D]");
  STUN_CHECK_EQ(n.size(0), a.size(0), "negatives must be [B, N, D]");
  STUN_CHECK_EQ(n.size(2), a.size(1), "negatives must be [B, N, D]");
  if (mask.defined()) STUN_CHECK_EQ(mask.sizes(), n.sizes().slice(0, 2), "neg_mask must be [B, N]");
}

// The mask as 0/1 in the embeddings' dtype, [B, N].
torch::Tensor mask_weights(const torch::Tensor& negatives, const torch::Tensor& mask) {
  if (!mask.defined())
    return torch::ones({negatives.size(0), negatives.size(1)}, negatives.options());
  return mask.to(negatives.options().dtype());
}

torch::Tensor reduce(const torch::Tensor& numerator, const torch::Tensor& denominator,
                     TupleReduction reduction) {
  if (reduction == TupleReduction::kPooled) return numerator.sum() / denominator.sum();
  return (numerator / denominator).mean();
}

void check_every_tuple_has_a_negative(const torch::Tensor& counts) {
  STUN_CHECK(counts.numel() == 0 || counts.min().item<double>() >= 1.0,
             "every tuple needs at least one negative");
}

}  // namespace

torch::Tensor contrastive_loss(const torch::Tensor& anchor, const torch::Tensor& positive,
                               const torch::Tensor& negatives, const torch::Tensor& neg_mask,
                               double margin, TupleReduction reduction) {
  check_tuple_shapes(anchor, positive, negatives, neg_mask);
  const torch::Tensor w = mask_weights(negatives, neg_mask);
  const torch::Tensor d_pos = distance(anchor, positive);                // [B]
  const torch::Tensor d_neg = distance(anchor.unsqueeze(1), negatives);  // [B, N]
  const torch::Tensor pos_term = 0.5 * d_pos.pow(2);
  const torch::Tensor neg_term = (0.5 * (margin - d_neg).clamp_min(0).pow(2) * w).sum(1);
  return reduce(pos_term + neg_term, 1 + w.sum(1), reduction);
}

torch::Tensor triplet_loss(const torch::Tensor& anchor, const torch::Tensor& positive,
                           const torch::Tensor& negatives, const torch::Tensor& neg_mask,
                           double margin, TupleReduction reduction) {
  check_tuple_shapes(anchor, positive, negatives, neg_mask);
  const torch::Tensor w = mask_weights(negatives, neg_mask);
  const torch::Tensor counts = w.sum(1);
  check_every_tuple_has_a_negative(counts);
  const torch::Tensor d_pos = distance(anchor, positive).unsqueeze(1);   // [B, 1]
  const torch::Tensor d_neg = distance(anchor.unsqueeze(1), negatives);  // [B, N]
  const torch::Tensor terms = (d_pos - d_neg + margin).clamp_min(0) * w;
  return reduce(terms.sum(1), counts, reduction);
}

torch::Tensor quadruplet_loss(const torch::Tensor& anchor, const torch::Tensor& positive,
                              const torch::Tensor& negatives, const torch::Tensor& negative2,
                              const torch::Tensor& neg_mask, double margin1, double margin2,
                              TupleReduction reduction) {
  check_tuple_shapes(anchor, positive, negatives, neg_mask);
  STUN_CHECK_EQ(negative2.sizes(), anchor.sizes(), "negative2 must be [B, D]");
  const torch::Tensor w = mask_weights(negatives, neg_mask);
  const torch::Tensor counts = w.sum(1);
  check_every_tuple_has_a_negative(counts);
  const torch::Tensor d_pos = distance(anchor, positive).unsqueeze(1);      // [B, 1]
  const torch::Tensor d_neg = distance(anchor.unsqueeze(1), negatives);     // [B, N]
  const torch::Tensor d_nn2 = distance(negatives, negative2.unsqueeze(1));  // [B, N]
  const torch::Tensor terms =
      ((d_pos - d_neg + margin1).clamp_min(0) + (d_pos - d_nn2 + margin2).clamp_min(0)) * w;
  return reduce(terms.sum(1), 2 * counts, reduction);
}

namespace {
void check_student_shapes(const torch::Tensor& mu_s, const torch::Tensor& mu_t,
                          const torch::Tensor& s) {
  STUN_CHECK_EQ(mu_s.dim(), 2, "student loss expects mu_student [B, D]");
  STUN_CHECK_EQ(mu_t.sizes(), mu_s.sizes(), "student loss expects mu_teacher as mu_student");
  STUN_CHECK_EQ(s.sizes(), mu_s.sizes(), "student loss expects s as mu_student");
}
}  // namespace

torch::Tensor student_loss_reference(const torch::Tensor& mu_student,
                                     const torch::Tensor& mu_teacher, const torch::Tensor& s,
                                     bool shift) {
  check_student_shapes(mu_student, mu_teacher, s);
  const torch::Tensor s_prime = shift ? (10 * s + 0.2).clamp(0, 1) : s;
  const torch::Tensor delta = (mu_student - mu_teacher).norm(2, 1, /*keepdim=*/true);  // [B, 1]
  return (delta / s_prime.exp() + s_prime).mean();
}

bool student_shift_for(TeacherLoss teacher_loss) {
  return teacher_loss != TeacherLoss::kContrastive;
}

torch::Tensor student_loss_gaussian_nll(const torch::Tensor& mu_student,
                                        const torch::Tensor& mu_teacher, const torch::Tensor& s) {
  check_student_shapes(mu_student, mu_teacher, s);
  const torch::Tensor per_dim = (mu_student - mu_teacher).pow(2) / (2 * s.exp()) + 0.5 * s;
  return per_dim.sum(1).mean();
}

torch::Tensor student_loss(StudentLossForm form, const torch::Tensor& mu_student,
                           const torch::Tensor& mu_teacher, const torch::Tensor& s,
                           TeacherLoss teacher_loss) {
  if (form == StudentLossForm::kGaussianNll)
    return student_loss_gaussian_nll(mu_student, mu_teacher, s);
  return student_loss_reference(mu_student, mu_teacher, s, student_shift_for(teacher_loss));
}

torch::Tensor sigma_sq_from_head(const torch::Tensor& s) { return s.exp(); }

}  // namespace stun
