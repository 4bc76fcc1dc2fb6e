#pragma once
// The AU-aware terms (paper Eq. 4, 7, 8, 10) as GPU losses; each ADDS its gradient.
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

// Eq. 7: p = sigmoid((alpha - tau) / eps). The paper's grid search gave tau = 0.15,
// eps = 0.05 (the default); it also mentions eps = 0.01 to sharpen the mapping.
struct AuProbability {
  float tau = 0.15f, eps = 0.05f;
  double operator()(double alpha) const;
};

// Eq. 8 over annotated entries (labels 0/1; other values such as 9 = not coded are skipped).
// alpha, labels f32[B,K]; galpha accumulated; loss f32[1].
void au_label_loss(vk::Recorder& rec, const Tensor& alpha, const Tensor& labels, const AuProbability& f, float lambda,
                   const Tensor& galpha, const Tensor& loss);

// Eq. 10 over pairs of AUs: indices ki, kj into the model's K AUs and the prior's
// conditionals a = p(z_i=1|z_j=1), b = p(z_i=1|z_j=0), c = p(z_j=1|z_i=1), d = p(z_j=1|z_i=0)
// (au::corr_pairs builds them from a prior table; plain data, so ops does not depend on au).
struct CorrPair {
  int64_t ki, kj;
  double a, b, c, d;
};
struct AuCorrTables {
  Tensor pairs, cond;  // u32[P,2] indices into K; f32[P,4] (a, b, c, d) conditionals
  int64_t P = 0;
};
AuCorrTables make_au_corr_tables(vk::Context& ctx, const std::vector<CorrPair>& pairs);
void au_corr_loss(vk::Recorder& rec, const Tensor& alpha, const AuCorrTables& t, const AuProbability& f, float lambda,
                  const Tensor& galpha, const Tensor& loss);

// Eq. 4 over groups of F consecutive images (B divisible by F). beta f32[B,N].
void id_consistency_loss(vk::Recorder& rec, const Tensor& beta, int64_t F, float lambda, const Tensor& gbeta,
                         const Tensor& loss);

namespace ref {
double au_label_loss(const std::vector<double>& alpha, const std::vector<double>& labels, const AuProbability& f,
                     double lambda, std::vector<double>& galpha);
double au_corr_loss(int64_t B, int64_t K, const std::vector<double>& alpha, const std::vector<CorrPair>& pairs,
                    const AuProbability& f, double lambda, std::vector<double>& galpha);
double id_consistency_loss(int64_t B, int64_t N, int64_t F, const std::vector<double>& beta, double lambda,
                           std::vector<double>& gbeta);
}  // namespace ref

}  // namespace auface::ops
