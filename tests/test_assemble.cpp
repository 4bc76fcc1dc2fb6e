// Shape assembly (Eq. 3, 5, 6): CPU reference, finite differences, GPU vs reference, determinism.
#include <cmath>
#include <cstring>

#include "model/device_model.h"
#include "model_fixtures.h"
#include "op_check.h"
#include "ops/assemble.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=AssembleTest.*): VkTest fails any validation message.
class AssembleTest : public VkTest {};

struct Inputs {
  int64_t B;
  std::vector<double> beta, eta, alpha;
};

Inputs random_inputs(const model::FaceModel& m, int64_t B, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Inputs in{B, {}, {}, {}};
  for (int64_t i = 0; i < B * m.identity_modes(); ++i) in.beta.push_back(g(rng));
  for (int64_t i = 0; i < B * m.au_count() * m.expression_shapes(); ++i) in.eta.push_back(0.5 * g(rng));
  for (int64_t i = 0; i < B * m.au_count(); ++i) in.alpha.push_back(std::abs(g(rng)));
  return in;
}

std::vector<float> to_f32(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }
std::vector<double> to_f64(const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); }

// L = <w, S(beta, eta, alpha)>: its gradient is the backward applied to gS = w.
TEST(AssembleRef, BackwardMatchesCentralDifferences) {
  const auto& m = test_model();
  const int64_t B = 2;
  Inputs in = random_inputs(m, B, 1);
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> w(static_cast<size_t>(B * m.vertices * 3));
  for (auto& x : w) x = g(rng);
  std::vector<double> gbeta, geta, galpha;
  ops::ref::assemble_backward(m, B, in.eta, in.alpha, w, gbeta, geta, galpha);
  // L as a function of one field of the inputs, the others held.
  auto loss_of = [&](std::vector<double> Inputs::*field) {
    return [&, field](const std::vector<double>& v) {
      Inputs x = in;
      x.*field = v;
      return dot(w, ops::ref::assemble_forward(m, B, x.beta, x.eta, x.alpha));
    };
  };
  const Fd o{1e-5, 1e-6, 0};
  expect_gradient("beta", in.beta, gbeta, loss_of(&Inputs::beta), o);
  expect_gradient("eta", in.eta, geta, loss_of(&Inputs::eta), o);
  expect_gradient("alpha", in.alpha, galpha, loss_of(&Inputs::alpha), o);
}

TEST(AssembleRef, TemplateWeightsReproduceTheTemplates) {
  // eta[k] = template weights, alpha = e_k: S - mean = B_au^0[k] inside the mask's core.
  const auto& m = test_model();
  const int64_t K = m.au_count(), M = m.expression_shapes(), V = m.vertices;
  for (int64_t k = 0; k < K; ++k) {
    std::vector<double> beta(m.identity_modes(), 0.0), alpha(K, 0.0), eta(K * M, 0.0);
    alpha[k] = 1.0;
    for (int64_t e = 0; e < M; ++e) eta[k * M + e] = m.au_template_weights[k * M + e];
    const auto S = ops::ref::assemble_forward(m, 1, beta, eta, alpha);
    for (int64_t v = 0; v < V; ++v) {
      if (m.au_masks[k * V + v] < 1.0f) continue;
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(S[3 * v + c] - m.mean[3 * v + c], m.au_templates[(k * V + v) * 3 + c], 1e-5);
    }
  }
}

struct GpuRun {
  std::vector<float> S, gbeta, geta, galpha;
};

GpuRun run_gpu(vk::Context& ctx, const model::DeviceModel& dm, const Inputs& in, const std::vector<double>& w) {
  const int64_t B = in.B;
  Tensor beta = Tensor::from<float>(ctx, to_f32(in.beta), {B, dm.N}, "beta");
  Tensor eta = Tensor::from<float>(ctx, to_f32(in.eta), {B, dm.K, dm.M}, "eta");
  Tensor alpha = Tensor::from<float>(ctx, to_f32(in.alpha), {B, dm.K}, "alpha");
  Tensor S = Tensor::empty(ctx, {B, dm.V, 3}, DType::f32, "S");
  Tensor gS = Tensor::from<float>(ctx, to_f32(w), {B, dm.V, 3}, "gS");
  Tensor gbeta = Tensor::empty(ctx, {B, dm.N}, DType::f32, "gbeta");
  Tensor geta = Tensor::empty(ctx, {B, dm.K, dm.M}, DType::f32, "geta");
  Tensor galpha = Tensor::empty(ctx, {B, dm.K}, DType::f32, "galpha");
  const auto scratch = ops::make_assemble_scratch(ctx, ops::assemble_dims(dm, beta));
  vk::Recorder rec(ctx);
  rec.begin();
  ops::assemble_forward(rec, dm, beta, eta, alpha, S);
  ops::assemble_backward(rec, dm, eta, alpha, gS, gbeta, geta, galpha, scratch);
  rec.end();
  rec.run();
  return GpuRun{S.download<float>(), gbeta.download<float>(), geta.download<float>(), galpha.download<float>()};
}

void gpu_matches_reference(vk::Context& ctx, const model::FaceModel& fm, int64_t B, uint32_t seed) {
  const auto dm = model::upload_model(ctx, fm);
  const Inputs in = random_inputs(fm, B, seed);
  std::mt19937 rng(seed + 1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> w(static_cast<size_t>(B * fm.vertices * 3));
  for (auto& x : w) x = float(g(rng));  // representable in f32 exactly, as uploaded
  // The reference runs on the f32-rounded inputs the GPU sees.
  const Inputs in32{B, to_f64(to_f32(in.beta)), to_f64(to_f32(in.eta)), to_f64(to_f32(in.alpha))};
  const auto S_ref = ops::ref::assemble_forward(fm, B, in32.beta, in32.eta, in32.alpha);
  std::vector<double> gbeta, geta, galpha;
  ops::ref::assemble_backward(fm, B, in32.eta, in32.alpha, w, gbeta, geta, galpha);
  const GpuRun r = run_gpu(ctx, dm, in, w);
  expect_close(r.S, S_ref, 1e-5, "S");
  expect_close(r.gbeta, gbeta, 1e-5, "gbeta");
  expect_close(r.geta, geta, 1e-5, "geta");
  expect_close(r.galpha, galpha, 1e-5, "galpha");
  // Determinism: the same inputs again, on fresh buffers, give the same bits.
  const GpuRun r2 = run_gpu(ctx, dm, in, w);
  expect_same_bits("gbeta", r.gbeta, r2.gbeta);
  expect_same_bits("geta", r.geta, r2.geta);
  expect_same_bits("galpha", r.galpha, r2.galpha);
  expect_same_bits("S", r.S, r2.S);
}

TEST_F(AssembleTest, AssembleMatchesReferenceOnTestModel) {
  gpu_matches_reference(ctx(), test_model(), 3, 11);  // one image per invocation
  gpu_matches_reference(ctx(), test_model(), 5, 12);  // 4 images per invocation, and a group of 1
}

TEST_F(AssembleTest, AssembleMatchesReferenceOnIct) {
  AUFACE_REQUIRE_ICT();
  model::FaceModel m = ict_model();
  gpu_matches_reference(ctx(), m, 2, 21);
}

TEST_F(AssembleTest, AssembleRejectsMismatchedShapes) {
  const auto dm = model::upload_model(ctx(), test_model());
  Tensor beta = Tensor::empty(ctx(), {2, dm.N}, DType::f32, "beta");
  Tensor eta = Tensor::empty(ctx(), {2, dm.K, dm.M + 1}, DType::f32, "eta");
  Tensor alpha = Tensor::empty(ctx(), {2, dm.K}, DType::f32, "alpha");
  Tensor S = Tensor::empty(ctx(), {2, dm.V, 3}, DType::f32, "S");
  vk::Recorder rec(ctx());
  rec.begin();
  try {
    ops::assemble_forward(rec, dm, beta, eta, alpha, S);
    FAIL();
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("'eta'"), std::string::npos) << e.what(); }
  rec.end();
}

}  // namespace
}  // namespace auface::test
