// Albedo + SH shading: basis constants, finite differences, GPU vs reference, determinism.
#include <cmath>
#include <cstring>

#include "model/au_model.h"
#include "model/device_model.h"
#include "model_fixtures.h"
#include "op_check.h"
#include "ops/shade.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=ShadeTest.*): VkTest fails any validation message.
class ShadeTest : public VkTest {};

struct Case {
  int64_t B, V, A;
  std::vector<double> delta, gamma, N, gC;
};

Case make_case(const model::FaceModel& m, int64_t B, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Case c{B, m.vertices, m.albedo_modes(), {}, {}, {}, {}};
  for (int64_t i = 0; i < B * c.A; ++i) c.delta.push_back(float(g(rng)));
  for (int64_t b = 0; b < B; ++b)
    for (int ch = 0; ch < 3; ++ch)
      for (int k = 0; k < 9; ++k) c.gamma.push_back(float((k == 0 ? 1.1 : 0.0) + 0.2 * g(rng)));
  for (int64_t i = 0; i < B * c.V; ++i) {
    double n[3] = {g(rng), g(rng), g(rng) + 2.0};
    const double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (double x : n) c.N.push_back(float(x / l));
  }
  for (int64_t i = 0; i < B * c.V * 3; ++i) c.gC.push_back(float(g(rng)));
  return c;
}

TEST(ShadeRef, NeutralLightReturnsTheAlbedoAndBasisIsOrthonormal) {
  const auto sh = ops::neutral_sh();
  std::vector<double> gamma;
  for (int ch = 0; ch < 3; ++ch)
    for (float x : sh) gamma.push_back(x);
  const std::vector<double> N = {0.3, -0.5, std::sqrt(1 - 0.09 - 0.25)};
  const auto C = ops::ref::shade_forward(1, 1, 0, {0.6f, 0.45f, 0.37f}, {}, {}, gamma, N);
  EXPECT_NEAR(C[0], 0.6, 1e-6);
  EXPECT_NEAR(C[2], 0.37, 1e-6);
  // Y_k = H_k / A_l integrate to delta_kl over the sphere (Monte Carlo on a Fibonacci lattice).
  const double A[9] = {M_PI,     2 * M_PI / 3, 2 * M_PI / 3, 2 * M_PI / 3, M_PI / 4,
                       M_PI / 4, M_PI / 4,     M_PI / 4,     M_PI / 4};
  double G[9][9] = {};
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (2.0 * i + 1) / n, r = std::sqrt(1 - z * z), phi = i * M_PI * (3 - std::sqrt(5.0));
    const double d[3] = {r * std::cos(phi), r * std::sin(phi), z};
    const auto H = ops::ref::sh_basis(d);
    for (int a = 0; a < 9; ++a)
      for (int b = 0; b < 9; ++b) G[a][b] += 4 * M_PI / n * (H[a] / A[a]) * (H[b] / A[b]);
  }
  for (int a = 0; a < 9; ++a)
    for (int b = 0; b < 9; ++b) EXPECT_NEAR(G[a][b], a == b ? 1.0 : 0.0, 2e-3) << a << "," << b;
}

TEST(ShadeRef, BackwardMatchesCentralDifferences) {
  const auto& m = test_model();
  Case c = make_case(m, 2, 1);
  std::vector<double> gd, gg, gn;
  ops::ref::shade_backward(c.B, c.V, c.A, m.albedo_mean, m.albedo_basis, c.delta, c.gamma, c.N, c.gC, gd, gg, gn);
  auto loss_of = [&](std::vector<double> Case::*field) {
    return [&, field](const std::vector<double>& v) {
      Case x = c;
      x.*field = v;
      return dot(c.gC, ops::ref::shade_forward(x.B, x.V, x.A, m.albedo_mean, m.albedo_basis, x.delta, x.gamma, x.N));
    };
  };
  expect_gradient("delta", c.delta, gd, loss_of(&Case::delta), {1e-6, 1e-5});
  expect_gradient("gamma", c.gamma, gg, loss_of(&Case::gamma), {1e-6, 1e-5});
  expect_gradient("N", c.N, gn, loss_of(&Case::N), {1e-6, 1e-5, 29});
}

// The GPU forward and backward against the double reference for the albedo basis `basis`
// [c.A, V, 3], given to the device in the general layout or, per_channel, as its fields.
void expect_shade_matches_reference(vk::Context& ctx, const std::vector<float>& tmean, const std::vector<float>& basis,
                                    const Case& c, bool per_channel) {
  SCOPED_TRACE(per_channel ? "per-channel albedo basis" : "general albedo basis");
  auto f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  const int64_t Vp = model::padded_vertices(c.V);
  Tensor tm = Tensor::from<float>(ctx, tmean, {c.V, 3}, "albedo mean");
  const std::vector<float> fields = model::channel_shared_fields(basis, c.A, c.V);
  ASSERT_TRUE(!per_channel || !fields.empty()) << "the basis is not per channel";
  Tensor tb = per_channel
                  ? Tensor::from<float>(ctx, model::pad_vertex_rows(fields, c.A / 3, c.V, 1), {c.A / 3, Vp}, "fields")
                  : Tensor::from<float>(ctx, model::pad_vertex_rows(basis, c.A, c.V, 3), {c.A, Vp, 3}, "basis");
  Tensor td = Tensor::from<float>(ctx, f32(c.delta), {c.B, c.A}, "delta");
  Tensor tg = Tensor::from<float>(ctx, f32(c.gamma), {c.B, 3, 9}, "gamma");
  Tensor tN = Tensor::from<float>(ctx, f32(c.N), {c.B, c.V, 3}, "N");
  Tensor tC = Tensor::empty(ctx, {c.B, c.V, 3}, DType::f32, "C");
  Tensor tgC = Tensor::from<float>(ctx, f32(c.gC), {c.B, c.V, 3}, "gC");
  Tensor tgd = Tensor::empty(ctx, {c.B, c.A}, DType::f32, "gdelta");
  Tensor tgg = Tensor::empty(ctx, {c.B, 3, 9}, DType::f32, "ggamma");
  Tensor tgN = Tensor::empty(ctx, {c.B, c.V, 3}, DType::f32, "gN");
  const auto scratch = ops::make_shade_scratch(ctx, c.B, c.V, c.A);
  vk::Recorder rec(ctx);
  rec.begin();
  ops::shade_forward(rec, {tm, tb, td, tg, tN}, tC);
  ops::shade_backward(rec, {tm, tb, td, tg, tN}, tgC, {tgd, tgg, tgN}, scratch);
  rec.end();
  rec.run();
  const auto C = ops::ref::shade_forward(c.B, c.V, c.A, tmean, basis, c.delta, c.gamma, c.N);
  std::vector<double> gd, gg, gn;
  ops::ref::shade_backward(c.B, c.V, c.A, tmean, basis, c.delta, c.gamma, c.N, c.gC, gd, gg, gn);
  expect_close(tC.download<float>(), C, 1e-5, "C");
  expect_close(tgd.download<float>(), gd, 1e-5, "gdelta");
  expect_close(tgg.download<float>(), gg, 1e-5, "ggamma");
  expect_close(tgN.download<float>(), gn, 1e-5, "gN");
  expect_rerun_identical(rec, {&tC, &tgd, &tgg, &tgN});
}

// A basis whose mode 3f + ch is a random field f in channel ch alone.
std::vector<float> per_channel_basis(int64_t fields, int64_t V, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 0.1f);
  std::vector<float> basis(size_t(3 * fields * V * 3), 0.0f);
  for (int64_t f = 0; f < fields; ++f)
    for (int64_t v = 0; v < V; ++v) {
      const float e = g(rng);
      for (int64_t ch = 0; ch < 3; ++ch) basis[size_t(((3 * f + ch) * V + v) * 3 + ch)] = e;
    }
  return basis;
}

TEST_F(ShadeTest, ShadeMatchesReferenceAndIsDeterministic) {
  const auto& m = test_model();
  expect_shade_matches_reference(ctx(), m.albedo_mean, m.albedo_basis, make_case(m, 3, 2), false);
}

TEST_F(ShadeTest, ShadeWithAPerChannelBasisMatchesReferenceInBothLayouts) {
  // 4 fields (12 modes): the backward's second invocation owns one field and two clamped rows.
  model::FaceModel m = test_model();
  m.albedo_basis = per_channel_basis(4, m.vertices, 7);
  const Case c = make_case(m, 3, 3);
  ASSERT_EQ(c.A, 12);
  for (bool per_channel : {false, true})
    expect_shade_matches_reference(ctx(), m.albedo_mean, m.albedo_basis, c, per_channel);
}

TEST(DeviceModel, PerChannelAlbedoFieldsAreFoundExactlyOrNotAtAll) {
  const int64_t V = 5;
  std::vector<float> basis = per_channel_basis(2, V, 1);
  const auto fields = model::channel_shared_fields(basis, 6, V);
  ASSERT_EQ(fields.size(), size_t(2 * V));
  for (int64_t f = 0; f < 2; ++f)
    for (int64_t v = 0; v < V; ++v)
      for (int64_t ch = 0; ch < 3; ++ch)
        EXPECT_EQ(fields[size_t(f * V + v)], basis[size_t(((3 * f + ch) * V + v) * 3 + ch)]);
  EXPECT_TRUE(model::channel_shared_fields(basis, 3, V).empty()) << "size mismatch";
  EXPECT_TRUE(model::channel_shared_fields(std::vector<float>(basis.begin(), basis.begin() + 4 * V * 3), 4, V).empty())
      << "modes not a multiple of 3";
  std::vector<float> leak = basis;
  leak[size_t((4 * V + 3) * 3 + 0)] = 1e-7f;  // mode 4 (field 1, channel 1) touches channel 0
  EXPECT_TRUE(model::channel_shared_fields(leak, 6, V).empty());
  std::vector<float> apart = basis;
  apart[size_t((5 * V + 2) * 3 + 2)] *= 1.001f;  // field 1 differs in channel 2
  EXPECT_TRUE(model::channel_shared_fields(apart, 6, V).empty());
  // The Laplacian eigenbasis auface builds for ICT-FaceKit is of this form: uploaded as fields.
  model::FaceModel m = test_model();
  model::AlbedoOptions o;
  o.eigenvectors = 3;
  model::build_albedo(m, o);
  EXPECT_EQ(model::channel_shared_fields(m.albedo_basis, m.albedo_modes(), m.vertices).size(), size_t(3 * m.vertices));
}

TEST_F(ShadeTest, AnEigenbasisAlbedoIsUploadedAsItsFields) {
  model::FaceModel m = test_model();
  model::AlbedoOptions o;
  o.eigenvectors = 3;
  model::build_albedo(m, o);
  const model::DeviceModel d = model::upload_model(ctx(), m);
  EXPECT_EQ(d.A, 9);
  EXPECT_EQ(d.albedo_basis.shape(), (Shape{3, d.Vp}));
  m.albedo_basis[3 * 5 + 1] = 0.01f;  // mode 0 now touches channel 1: a general basis
  EXPECT_EQ(model::upload_model(ctx(), m).albedo_basis.shape(), (Shape{9, d.Vp, 3}));
}

}  // namespace
}  // namespace auface::test
