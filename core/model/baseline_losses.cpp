#include "core/model/baseline_losses.h"

#include <cmath>

#include "core/util/error.h"

namespace stun {

std::pair<torch::Tensor, torch::Tensor> btl_tau_moments(
    const torch::Tensor& mu_a, const torch::Tensor& v_a, const torch::Tensor& mu_p,
    const torch::Tensor& v_p, const torch::Tensor& mu_n, const torch::Tensor& v_n) {
  STUN_CHECK_EQ(mu_a.dim(), 2, "btl_tau_moments: means must be [T, D]");
  STUN_CHECK_EQ(mu_p.sizes(), mu_a.sizes(), "btl_tau_moments: means must be of one shape");
  STUN_CHECK_EQ(mu_n.sizes(), mu_a.sizes(), "btl_tau_moments: means must be of one shape");
  const auto mu_a2 = mu_a.square(), mu_p2 = mu_p.square(), mu_n2 = mu_n.square();
  const auto mean = (mu_p2 + v_p - mu_n2 - v_n - 2 * mu_a * (mu_p - mu_n)).sum(1);
  const auto t1 = v_p.square() + 2 * mu_p2 * v_p + 2 * (v_a + mu_a2) * (v_p + mu_p2) -
                  2 * mu_a2 * mu_p2 - 4 * mu_a * mu_p * v_p;
  const auto t2 = v_n.square() + 2 * mu_n2 * v_n + 2 * (v_a + mu_a2) * (v_n + mu_n2) -
                  2 * mu_a2 * mu_n2 - 4 * mu_a * mu_n * v_n;
  const auto t3 = 4 * mu_p * mu_n * v_a;
  const auto var = (2 * t1 + 2 * t2 - 2 * t3).sum(1);
  return {mean, var};
}

torch::Tensor kl_to_isotropic_prior(const torch::Tensor& mu, const torch::Tensor& v, double v0) {
  STUN_CHECK_EQ(mu.dim(), 2, "kl_to_isotropic_prior: mu [T, D]");
  STUN_CHECK_EQ(v.sizes().vec(), (std::vector<int64_t>{mu.size(0), 1}),
                "kl_to_isotropic_prior: v [T, 1]");
  const double d = double(mu.size(1));
  const auto vv = v.squeeze(1);
  return 0.5 * (d * vv / v0 + mu.square().sum(1) / v0 - d + d * (std::log(v0) - vv.log()));
}

torch::Tensor bayesian_triplet_loss(const torch::Tensor& anchor, const torch::Tensor& var_anchor,
                                    const torch::Tensor& positive,
                                    const torch::Tensor& var_positive,
                                    const torch::Tensor& negatives,
                                    const torch::Tensor& var_negatives,
                                    const torch::Tensor& neg_mask, const BtlOptions& o) {
  STUN_CHECK_EQ(negatives.dim(), 3, "bayesian_triplet_loss: negatives [B, N, D]");
  STUN_CHECK_EQ(anchor.dim(), 2, "bayesian_triplet_loss: anchor [B, D]");
  const int64_t b = negatives.size(0), n = negatives.size(1), d = negatives.size(2);
  const double v0 = o.prior_variance > 0 ? o.prior_variance : 1.0 / double(d);
  // Every (a, p, n_j) as one row.
  const auto mu_a = anchor.unsqueeze(1).expand({b, n, d}).reshape({b * n, d});
  const auto mu_p = positive.unsqueeze(1).expand({b, n, d}).reshape({b * n, d});
  const auto mu_n = negatives.reshape({b * n, d});
  const auto v_a = var_anchor.unsqueeze(1).expand({b, n, 1}).reshape({b * n, 1});
  const auto v_p = var_positive.unsqueeze(1).expand({b, n, 1}).reshape({b * n, 1});
  const auto v_n = var_negatives.reshape({b * n, 1});
  const auto [mean, var] = btl_tau_moments(mu_a, v_a, mu_p, v_p, mu_n, v_n);
  // Phi(x) = 0.5 erfc(-x / sqrt 2); the released code adds 1e-8 to sigma and the probability.
  const auto z = (o.margin - mean) / (var.clamp_min(0).sqrt() + 1e-8);
  const auto prob = 0.5 * torch::erfc(-z / std::sqrt(2.0));
  auto nll = -(prob + 1e-8).log();
  torch::Tensor nll_mean;
  if (neg_mask.defined()) {
    const auto m = neg_mask.reshape({b * n}).to(nll.dtype());
    nll_mean = (nll * m).sum() / m.sum().clamp_min(1);
  } else {
    nll_mean = nll.mean();
  }
  const auto kl = kl_to_isotropic_prior(anchor, var_anchor, v0).mean() +
                  kl_to_isotropic_prior(positive, var_positive, v0).mean() +
                  kl_to_isotropic_prior(mu_n, v_n, v0).mean();
  return nll_mean + o.kl_weight * kl;
}

torch::Tensor mls_score(const torch::Tensor& mu1, const torch::Tensor& s1, const torch::Tensor& mu2,
                        const torch::Tensor& s2) {
  STUN_CHECK_EQ(mu2.sizes(), mu1.sizes(), "mls_score: all inputs must be of one shape");
  STUN_CHECK_EQ(s1.sizes(), mu1.sizes(), "mls_score: all inputs must be of one shape");
  STUN_CHECK_EQ(s2.sizes(), mu1.sizes(), "mls_score: all inputs must be of one shape");
  const auto v = s1 + s2;
  return -((mu1 - mu2).square() / v + v.log()).sum(1);
}

torch::Tensor mls_loss(const torch::Tensor& mu1, const torch::Tensor& s1, const torch::Tensor& mu2,
                       const torch::Tensor& s2) {
  return -mls_score(mu1, s1, mu2, s2).mean();
}

}  // namespace stun
