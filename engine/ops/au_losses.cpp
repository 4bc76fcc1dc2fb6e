#include "ops/au_losses.h"

#include <algorithm>
#include <cmath>

#include "kernel_limits.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

double AuProbability::operator()(double alpha) const { return 1.0 / (1.0 + std::exp(-(alpha - tau) / eps)); }

void au_label_loss(vk::Recorder& rec, const Tensor& alpha, const Tensor& labels, const AuProbability& f, float lambda,
                   const Tensor& galpha, const Tensor& loss) {
  if (alpha.rank() != 2) throw InputError("au_label_loss: alpha " + alpha.describe() + " must be [B, K]");
  const int64_t B = alpha.dim(0), K = alpha.dim(1);
  labels.expect({B, K}, DType::f32);
  galpha.expect({B, K}, DType::f32);
  loss.expect({1}, DType::f32);
  if (!(f.eps > 0)) throw InputError("AU probability temperature eps must be positive");
  struct Push {
    uint32_t B, K;
    float tau, eps, lambda;
  };
  rec.dispatch(rec.context().kernel("au_label_loss"), {alpha, labels, galpha, loss},
               Push{uint32_t(B), uint32_t(K), f.tau, f.eps, lambda}, vk::Groups{1, 1, 1}, "au_label_loss");
}

AuCorrTables make_au_corr_tables(vk::Context& ctx, const std::vector<CorrPair>& pairs) {
  if (pairs.empty()) throw InputError("the AU prior has no pair whose AUs are both in the model");
  for (const auto& p : pairs)
    if (p.ki < 0 || p.kj < 0 || p.ki >= int64_t(AUFACE_MAX_AUS) || p.kj >= int64_t(AUFACE_MAX_AUS))
      throw InputError("au_corr_loss: AU index out of the kernel's range 0.." + std::to_string(AUFACE_MAX_AUS - 1));
  std::vector<uint32_t> idx;
  std::vector<float> cond;
  for (const auto& p : pairs) {
    idx.insert(idx.end(), {uint32_t(p.ki), uint32_t(p.kj)});
    cond.insert(cond.end(), {float(p.a), float(p.b), float(p.c), float(p.d)});
  }
  const int64_t P = static_cast<int64_t>(pairs.size());
  return AuCorrTables{Tensor::from<uint32_t>(ctx, idx, {P, 2}, "AU pairs"),
                      Tensor::from<float>(ctx, cond, {P, 4}, "AU prior conditionals"), P};
}

void au_corr_loss(vk::Recorder& rec, const Tensor& alpha, const AuCorrTables& t, const AuProbability& f, float lambda,
                  const Tensor& galpha, const Tensor& loss) {
  if (alpha.rank() != 2) throw InputError("au_corr_loss: alpha " + alpha.describe() + " must be [B, K]");
  const int64_t B = alpha.dim(0), K = alpha.dim(1);
  if (K > int64_t(AUFACE_MAX_AUS))
    throw InputError("au_corr_loss: the kernel handles at most " + std::to_string(AUFACE_MAX_AUS) + " AUs (alpha " +
                     alpha.describe() + ")");
  galpha.expect({B, K}, DType::f32);
  loss.expect({1}, DType::f32);
  struct Push {
    uint32_t B, K, P;
    float tau, eps, lambda;
  };
  rec.dispatch(rec.context().kernel("au_corr_loss"), {alpha, t.pairs, t.cond, galpha, loss},
               Push{uint32_t(B), uint32_t(K), uint32_t(t.P), f.tau, f.eps, lambda}, vk::Groups{1, 1, 1},
               "au_corr_loss");
}

void id_consistency_loss(vk::Recorder& rec, const Tensor& beta, int64_t F, float lambda, const Tensor& gbeta,
                         const Tensor& loss) {
  if (beta.rank() != 2) throw InputError("id_consistency_loss: beta " + beta.describe() + " must be [B, N]");
  const int64_t B = beta.dim(0), N = beta.dim(1);
  if (F < 2 || B % F)
    throw InputError("id_consistency_loss: batch " + std::to_string(B) + " is not groups of F = " + std::to_string(F) +
                     " >= 2");
  gbeta.expect({B, N}, DType::f32);
  loss.expect({1}, DType::f32);
  struct Push {
    uint32_t B, N, F;
    float lambda;
  };
  rec.dispatch(rec.context().kernel("id_consistency"), {beta, gbeta, loss},
               Push{uint32_t(B), uint32_t(N), uint32_t(F), lambda}, vk::Groups{1, 1, 1}, "id_consistency");
}

namespace ref {

double au_label_loss(const std::vector<double>& alpha, const std::vector<double>& labels, const AuProbability& f,
                     double lambda, std::vector<double>& galpha) {
  galpha.assign(alpha.size(), 0.0);
  double n = 0;
  for (double z : labels) n += (z == 0 || z == 1);
  const double norm = lambda / std::max(n, 1.0);
  double loss = 0;
  for (size_t i = 0; i < alpha.size(); ++i) {
    const double z = labels[i];
    if (!(z == 0 || z == 1)) continue;
    const double p = f(alpha[i]);
    loss -= norm * (z * std::log(p) + (1 - z) * std::log(1 - p));
    galpha[i] = norm * (p - z) / f.eps;
  }
  return loss;
}

double au_corr_loss(int64_t B, int64_t K, const std::vector<double>& alpha, const std::vector<CorrPair>& pairs,
                    const AuProbability& f, double lambda, std::vector<double>& galpha) {
  galpha.assign(alpha.size(), 0.0);
  const double norm = lambda / (double(B) * double(std::max<size_t>(pairs.size(), 1)));
  auto kl = [](double x, double q) { return x * std::log(x / q) + (1 - x) * std::log((1 - x) / (1 - q)); };
  double loss = 0;
  for (int64_t b = 0; b < B; ++b) {
    std::vector<double> gp(static_cast<size_t>(K), 0.0);
    for (const auto& e : pairs) {
      const double pi = std::clamp(f(alpha[b * K + e.ki]), 1e-6, 1 - 1e-6),
                   pj = std::clamp(f(alpha[b * K + e.kj]), 1e-6, 1 - 1e-6);
      const double qi = pj * e.a + (1 - pj) * e.b, qj = pi * e.c + (1 - pi) * e.d;
      loss += norm * (kl(pi, qi) + kl(pj, qj));
      const double dqi = (1 - pi) / (1 - qi) - pi / qi, dqj = (1 - pj) / (1 - qj) - pj / qj;
      gp[e.ki] += std::log(pi / qi) - std::log((1 - pi) / (1 - qi)) + dqj * (e.c - e.d);
      gp[e.kj] += std::log(pj / qj) - std::log((1 - pj) / (1 - qj)) + dqi * (e.a - e.b);
    }
    for (int64_t k = 0; k < K; ++k) {
      const double p = f(alpha[b * K + k]);
      galpha[b * K + k] = norm * gp[k] * p * (1 - p) / f.eps;
    }
  }
  return loss;
}

double id_consistency_loss(int64_t B, int64_t N, int64_t F, const std::vector<double>& beta, double lambda,
                           std::vector<double>& gbeta) {
  gbeta.assign(beta.size(), 0.0);
  const int64_t G = B / F;
  const double norm = lambda / (double(G) * 2.0 * F * (F - 1));
  double loss = 0;
  for (int64_t i = 0; i < B; ++i) {
    const int64_t g0 = (i / F) * F;
    for (int64_t j = g0; j < g0 + F; ++j) {
      if (j == i) continue;
      double d2 = 0;
      for (int64_t n = 0; n < N; ++n) d2 += (beta[i * N + n] - beta[j * N + n]) * (beta[i * N + n] - beta[j * N + n]);
      const double len = std::sqrt(d2 + 1e-12);
      loss += norm * len;
      for (int64_t n = 0; n < N; ++n) gbeta[i * N + n] += norm * 2 * (beta[i * N + n] - beta[j * N + n]) / len;
    }
  }
  return loss;
}

}  // namespace ref

}  // namespace auface::ops
