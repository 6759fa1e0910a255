#pragma once
// Losses of the baselines of Table I (docs/method.md "Baselines"):
// the Bayesian triplet loss (Warburg et al., ICCV 2021) and PFE's mutual
// likelihood score (Shi and Jain, ICCV 2019).
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <torch/torch.h>

namespace stun {

// BTL's parameters: the released code's defaults (margin 0, KL weight 1e-6).
// The prior variance is 1/D by default (btl_default_prior_variance): a unit
// vector's per-dimension spread.
struct BtlOptions {
  double margin = 0.0;
  double kl_weight = 1e-6;
  double prior_variance = 0;  // <= 0: 1 / D
};

// Mean and variance of tau = ||a - p||^2 - ||a - n||^2 for independent
// Gaussian embeddings a ~ N(mu_a, v_a), p ~ N(mu_p, v_p), n ~ N(mu_n, v_n)
// with diagonal variances (v: [T, D], or [T, 1] for isotropic ones, which
// broadcast). mu: [T, D]. Returns {E[tau] [T], Var[tau] [T]}:
//   E   = sum_d mu_p^2 + v_p - mu_n^2 - v_n - 2 mu_a (mu_p - mu_n)
//   Var = sum_d 2 T1 + 2 T2 - 2 T3 with
//   T1 = v_p^2 + 2 mu_p^2 v_p + 2 (v_a + mu_a^2)(v_p + mu_p^2) - 2 mu_a^2 mu_p^2 - 4 mu_a mu_p v_p
//   T2 = the same with n for p,  T3 = 4 mu_p mu_n v_a.
std::pair<torch::Tensor, torch::Tensor> btl_tau_moments(
    const torch::Tensor& mu_a, const torch::Tensor& v_a, const torch::Tensor& mu_p,
    const torch::Tensor& v_p, const torch::Tensor& mu_n, const torch::Tensor& v_n);

// KL(N(mu, v I) || N(0, v0 I)) per row, D = mu.size(1), v: [T, 1]:
//   0.5 (D v / v0 + ||mu||^2 / v0 - D + D log(v0 / v)).
torch::Tensor kl_to_isotropic_prior(const torch::Tensor& mu, const torch::Tensor& v, double v0);

// The Bayesian triplet loss over B tuples with N negative slots:
//   mean over real (a, p, n) triplets of -log(Phi((m - E[tau]) / sqrt(Var[tau])) + 1e-8)
//   + kl_weight * (mean KL of the anchors + of the positives + of the negatives).
// anchor, positive [B, D]; var_anchor, var_positive [B, 1]; negatives
// [B, N, D]; var_negatives [B, N, 1]; neg_mask [B, N] bool (undefined: all real).
torch::Tensor bayesian_triplet_loss(const torch::Tensor& anchor, const torch::Tensor& var_anchor,
                                    const torch::Tensor& positive,
                                    const torch::Tensor& var_positive,
                                    const torch::Tensor& negatives,
                                    const torch::Tensor& var_negatives,
                                    const torch::Tensor& neg_mask = {},
                                    const BtlOptions& options = {});

// PFE's mutual likelihood score per row: mu [B, D], s = sigma^2 [B, D]:
//   -sum_d ((mu1 - mu2)^2 / (s1 + s2) + log(s1 + s2)).
torch::Tensor mls_score(const torch::Tensor& mu1, const torch::Tensor& s1, const torch::Tensor& mu2,
                        const torch::Tensor& s2);
// PFE's loss: -MLS averaged over the pairs.
torch::Tensor mls_loss(const torch::Tensor& mu1, const torch::Tensor& s1, const torch::Tensor& mu2,
                       const torch::Tensor& s2);

}  // namespace stun
