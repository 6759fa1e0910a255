#pragma once
// Teacher losses (contrastive, triplet, quadruplet) and the student loss in
// its two forms, as docs/method.md ("Teacher losses", "Student loss")
// defines them. All return a scalar tensor that backpropagates into every
// input.
//
// Shapes: B tuples, D dimensions, N negative slots per tuple.
//   anchor, positive: [B, D]
//   negatives:        [B, N, D]
//   neg_mask:         [B, N] bool, true where the slot holds a real negative
//                     (a tuple may have fewer than N); an undefined tensor
//                     means every slot is real.
// d is the Euclidean distance as torch.nn.functional.pairwise_distance
// computes it: ||x - y + 1e-6||_2 (the small offset keeps the gradient finite
// when x == y; the released code's TripletMarginLoss uses the same).
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <torch/torch.h>

#include <string>

namespace stun {

enum class TeacherLoss { kContrastive, kTriplet, kQuadruplet };
// "contrastive", "triplet", "quadruplet".
std::string to_string(TeacherLoss loss);
// Inverse of to_string; throws StunError naming the accepted values.
TeacherLoss teacher_loss_from_string(const std::string& name);
// docs/method.md "Teacher losses": contrastive 0.4, triplet 0.1, quadruplet 0.1 (m1 = m2).
double default_margin(TeacherLoss loss);

// How per-tuple values combine into the batch value.
enum class TupleReduction {
  kMeanOverTuples,  // per tuple by its own count (docs/method.md), then mean over tuples
  kPooled,  // released code: sum over the batch divided by the batch's total count; equal to
            // kMeanOverTuples when every tuple has the same number of negatives
};

// Per tuple: (0.5 d(a,p)^2 + sum_n 0.5 max(m - d(a,n), 0)^2) / (1 + #negatives).
torch::Tensor contrastive_loss(const torch::Tensor& anchor, const torch::Tensor& positive,
                               const torch::Tensor& negatives, const torch::Tensor& neg_mask = {},
                               double margin = 0.4,
                               TupleReduction reduction = TupleReduction::kMeanOverTuples);

// Per tuple: sum_n max(d(a,p) - d(a,n) + m, 0) / #negatives. Every tuple needs
// at least one negative (mining skips queries without any).
torch::Tensor triplet_loss(const torch::Tensor& anchor, const torch::Tensor& positive,
                           const torch::Tensor& negatives, const torch::Tensor& neg_mask = {},
                           double margin = 0.1,
                           TupleReduction reduction = TupleReduction::kMeanOverTuples);

// Quadruplet (Chen et al. 2017) with second negative n2 [B, D], a negative of
// every other image of its tuple. Per tuple:
//   sum_n [max(d(a,p) - d(a,n) + m1, 0) + max(d(a,p) - d(n,n2) + m2, 0)] / (2 #negatives).
torch::Tensor quadruplet_loss(const torch::Tensor& anchor, const torch::Tensor& positive,
                              const torch::Tensor& negatives, const torch::Tensor& negative2,
                              const torch::Tensor& neg_mask = {}, double margin1 = 0.1,
                              double margin2 = 0.1,
                              TupleReduction reduction = TupleReduction::kMeanOverTuples);

enum class StudentLossForm {
  kReference,    // released code (default; produced the paper's Table I)
  kGaussianNll,  // the paper's equation
};
// "reference", "gaussian-nll".
std::string to_string(StudentLossForm form);
StudentLossForm student_loss_form_from_string(const std::string& name);

// Released-code form. mu_student, mu_teacher, s: [B, D]; s is the head output
// (sigmoid). With s' = clamp(10 s + 0.2, 0, 1) when `shift` (triplet and
// quadruplet teachers) and s' = s otherwise (contrastive), and
// delta = ||mu_S - mu_T||_2 per image (not squared):
//   loss = mean over b, d of delta_b / exp(s'_bd) + s'_bd.
torch::Tensor student_loss_reference(const torch::Tensor& mu_student,
                                     const torch::Tensor& mu_teacher, const torch::Tensor& s,
                                     bool shift);
// True for the teacher losses whose student gets the clamp shift.
bool student_shift_for(TeacherLoss teacher_loss);

// Paper form: s is read as log sigma^2. Per image
//   sum_d (mu_S - mu_T)^2 / (2 exp(s)) + 0.5 s, averaged over the batch.
torch::Tensor student_loss_gaussian_nll(const torch::Tensor& mu_student,
                                        const torch::Tensor& mu_teacher, const torch::Tensor& s);

// Dispatches on `form`; `teacher_loss` decides the reference form's shift.
torch::Tensor student_loss(StudentLossForm form, const torch::Tensor& mu_student,
                           const torch::Tensor& mu_teacher, const torch::Tensor& s,
                           TeacherLoss teacher_loss);

// The evaluation's variance: sigma^2 = exp(s) of the unshifted head output.
torch::Tensor sigma_sq_from_head(const torch::Tensor& s);

}  // namespace stun
