#include "ops/deformation.h"

#include <cmath>

#include "ops/reduce.h"
#include "ops/ref_math.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

namespace {

using ref::dmat3;
using ref::dvec3;
using ref::load3;

struct DgPush {  // shaders/deformation.glsl
  uint32_t B, V, T, K, M, N;
  float lambda;
};
static_assert(sizeof(DgPush) == 28);

dmat3 frame(const dvec3& a, const dvec3& b, const dvec3& c) {
  const dvec3 e1 = b - a, e2 = c - a, n = glm::cross(e1, e2);
  const double len = glm::length(n);
  return dmat3(e1, e2, len > 0 ? n / std::sqrt(len) : dvec3(0.0));  // columns
}

void frame_grad(const dvec3& a, const dvec3& b, const dvec3& c, const dmat3& g, dvec3& ga, dvec3& gb, dvec3& gc) {
  const dvec3 e1 = b - a, e2 = c - a, n = glm::cross(e1, e2);
  const double len = glm::length(n);
  dvec3 g1 = g[0], g2 = g[1];
  if (len > 0) {
    const dvec3 gn = (g[2] - n * (glm::dot(n, g[2]) / (2 * len * len))) / std::sqrt(len);
    g1 += glm::cross(e2, gn);
    g2 += glm::cross(gn, e1);
  }
  gb = g1;
  gc = g2;
  ga = -(g1 + g2);
}

}  // namespace

DgTemplate make_dg_template(vk::Context& ctx, const model::FaceModel& m) {
  const int64_t K = m.au_count(), T = m.triangle_count(), V = m.vertices;
  std::vector<double> src(m.template_neutral.begin(), m.template_neutral.end());
  std::vector<float> G0;
  G0.reserve(size_t(K * T * 9));
  for (int64_t k = 0; k < K; ++k) {
    std::vector<double> dst(src);
    for (int64_t i = 0; i < V * 3; ++i) dst[i] += m.au_templates[k * V * 3 + i];
    const auto G = ref::deformation_gradients(src, dst, m.triangles);
    for (int64_t t = 0; t < T; ++t)
      for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) G0.push_back(float(G[t * 9 + r * 3 + c]));  // column-major
  }
  return DgTemplate{Tensor::from<float>(ctx, G0, {K, T, 9}, "template deformation gradients"), K, T};
}

DgScratch make_dg_scratch(vk::Context& ctx, const model::DeviceModel& dm, int64_t B) {
  const int64_t n = B * dm.K * dm.T;
  auto f = [&](Shape s, const char* name) { return Tensor::empty(ctx, std::move(s), DType::f32, name); };
  DgScratch s{f({B, dm.V, 3}, "dg S_neu"),           f({B, dm.K, dm.V, 3}, "dg B_au"),   f({n}, "dg terms"),
              f({n * 6, 4}, "dg vertex terms"),      f({B, dm.K, dm.Vp, 3}, "dg gB_au"), f({B, dm.V, 3}, "dg gS_neu"),
              f({sum_scratch_elements(n)}, "dg sum")};
  s.gBau.fill(0.0f);  // rows past V are never written (padded layout of the bases)
  return s;
}

void deformation_loss(vk::Recorder& rec, const DgModel& model, const Tensor& beta, const Tensor& eta, float lambda,
                      const Tensor& gbeta, const Tensor& geta, const Tensor& loss, const DgScratch& s) {
  const model::DeviceModel& dm = model.dm;
  const VertexTriangles& topo = model.topo;
  const DgTemplate& tmpl = model.tmpl;
  if (beta.rank() != 2) throw InputError("deformation_loss: beta " + beta.describe() + " must be [B, N]");
  const int64_t B = beta.dim(0);
  beta.expect({B, dm.N}, DType::f32);
  eta.expect({B, dm.K, dm.M}, DType::f32);
  gbeta.expect({B, dm.N}, DType::f32);
  geta.expect({B, dm.K, dm.M}, DType::f32);
  loss.expect({1}, DType::f32);
  s.Sneu.expect({B, dm.V, 3}, DType::f32);
  if (tmpl.K != dm.K || tmpl.T != dm.T)
    throw InputError("deformation_loss: the template gradients belong to another model");
  const DgPush p{uint32_t(B), uint32_t(dm.V), uint32_t(dm.T), uint32_t(dm.K), uint32_t(dm.M), uint32_t(dm.N), lambda};
  vk::Context& ctx = rec.context();
  if (s.gBau.numel() != B * dm.K * dm.Vp * 3)
    throw InputError("deformation_loss: the scratch was made for another batch");
  const uint32_t vg = uint32_t(vk::ceil_div(dm.V, 256));
  rec.dispatch(ctx.kernel("deformation_bau"),
               {dm.mean, dm.id_basis, dm.exp_basis, dm.au_masks, beta, s.Sneu, s.Bau, eta}, p,
               vk::Groups{vg, uint32_t(B), 1}, "dg/blendshapes");
  rec.dispatch(ctx.kernel("deformation_loss"), {s.Sneu, s.Bau, dm.triangles, tmpl.G0, s.terms, s.grad}, p,
               vk::Groups{uint32_t(vk::ceil_div(dm.T, 64)), uint32_t(dm.K), uint32_t(B)}, "dg/triangles");
  rec.dispatch(ctx.kernel("deformation_gather"), {topo.offsets, topo.entries, s.grad, s.gBau, s.gSneu, dm.au_masks}, p,
               vk::Groups{vg, uint32_t(B), 1}, "dg/gather");
  rec.dispatch(ctx.kernel("deformation_reduce"), {dm.id_basis, s.gSneu, gbeta}, p, vk::groups_1d(ctx, B * dm.N),
               "dg/beta");
  rec.dispatch(ctx.kernel("deformation_eta"), {dm.exp_basis, s.gBau, geta}, p, vk::groups_1d(ctx, B * dm.M), "dg/eta");
  sum(rec, s.terms, loss, s.sum);
}

namespace ref {

std::vector<double> deformation_gradients(const std::vector<double>& src, const std::vector<double>& dst,
                                          const std::vector<uint32_t>& tris) {
  std::vector<double> out;
  for (size_t t = 0; t + 2 < tris.size(); t += 3) {
    const dmat3 Fs = frame(load3(src, tris[t]), load3(src, tris[t + 1]), load3(src, tris[t + 2]));
    const dmat3 Fd = frame(load3(dst, tris[t]), load3(dst, tris[t + 1]), load3(dst, tris[t + 2]));
    const dmat3 G = std::abs(glm::determinant(Fs)) < 1e-12 ? dmat3(0.0) : Fd * glm::inverse(Fs);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out.push_back(G[c][r]);  // row-major
  }
  return out;
}

double deformation_loss(const model::FaceModel& m, int64_t B, const std::vector<double>& beta,
                        const std::vector<double>& eta, double lambda, std::vector<double>& gbeta,
                        std::vector<double>& geta) {
  const int64_t V = m.vertices, N = m.identity_modes(), M = m.expression_shapes(), K = m.au_count(),
                T = m.triangle_count();
  gbeta.assign(size_t(B * N), 0.0);
  geta.assign(size_t(B * K * M), 0.0);
  std::vector<double> tsrc(m.template_neutral.begin(), m.template_neutral.end());
  const double scale = lambda / (double(B) * double(T));
  double loss = 0;
  for (int64_t b = 0; b < B; ++b) {
    std::vector<double> sneu(size_t(V * 3));
    for (int64_t i = 0; i < V * 3; ++i) {
      double s = m.mean[i];
      for (int64_t n = 0; n < N; ++n) s += beta[b * N + n] * m.id_basis[n * V * 3 + i];
      sneu[i] = s;
    }
    std::vector<double> gS(size_t(V * 3), 0.0);
    for (int64_t k = 0; k < K; ++k) {
      std::vector<double> bau(size_t(V * 3), 0.0), tdst(tsrc), dst(size_t(V * 3)), gB(size_t(V * 3), 0.0);
      for (int64_t v = 0; v < V; ++v)
        for (int c = 0; c < 3; ++c) {
          double d = 0;
          for (int64_t e = 0; e < M; ++e) d += eta[(b * K + k) * M + e] * m.exp_basis[(e * V + v) * 3 + c];
          bau[3 * v + c] = m.au_masks[k * V + v] * d;
        }
      for (int64_t i = 0; i < V * 3; ++i) {
        tdst[i] += m.au_templates[k * V * 3 + i];
        dst[i] = sneu[i] + bau[i];
      }
      const auto G0 = deformation_gradients(tsrc, tdst, m.triangles);
      for (int64_t t = 0; t < T; ++t) {
        const uint32_t i0 = m.triangles[3 * t], i1 = m.triangles[3 * t + 1], i2 = m.triangles[3 * t + 2];
        const dmat3 Fs = frame(load3(sneu, i0), load3(sneu, i1), load3(sneu, i2));
        const dmat3 Fd = frame(load3(dst, i0), load3(dst, i1), load3(dst, i2));
        if (std::abs(glm::determinant(Fs)) < 1e-12) continue;
        const dmat3 Fsi = glm::inverse(Fs), G = Fd * Fsi;
        dmat3 D;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) D[c][r] = G[c][r] - G0[t * 9 + r * 3 + c];  // G0 row-major
        const double nrm = std::sqrt(ref::frobenius(D, D) + 1e-12);
        loss += scale * nrm;
        const dmat3 Gh = (scale / nrm) * D;
        const dmat3 gFd = Gh * glm::transpose(Fsi), gFs = -glm::transpose(G) * Gh * glm::transpose(Fsi);
        dvec3 ga, gb, gc;
        frame_grad(load3(dst, i0), load3(dst, i1), load3(dst, i2), gFd, ga, gb, gc);
        ref::add3(gB, i0, ga);
        ref::add3(gB, i1, gb);
        ref::add3(gB, i2, gc);
        frame_grad(load3(sneu, i0), load3(sneu, i1), load3(sneu, i2), gFs, ga, gb, gc);
        ref::add3(gS, i0, ga);
        ref::add3(gS, i1, gb);
        ref::add3(gS, i2, gc);
      }
      for (int64_t i = 0; i < V * 3; ++i) gS[i] += gB[i];
      for (int64_t e = 0; e < M; ++e) {
        double g = 0;
        for (int64_t v = 0; v < V; ++v)
          for (int c = 0; c < 3; ++c) g += m.au_masks[k * V + v] * m.exp_basis[(e * V + v) * 3 + c] * gB[3 * v + c];
        geta[(b * K + k) * M + e] += g;
      }
    }
    for (int64_t n = 0; n < N; ++n) {
      double g = 0;
      for (int64_t i = 0; i < V * 3; ++i) g += m.id_basis[n * V * 3 + i] * gS[i];
      gbeta[b * N + n] += g;
    }
  }
  return loss;
}

}  // namespace ref

}  // namespace auface::ops
