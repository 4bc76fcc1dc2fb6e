// Landmark and photometric losses against their references (the regulariser, the optimiser
// and the landmark fit through the objective: test_objective.cpp).
#include <array>
#include <bit>
#include <cmath>
#include <cstring>

#include "model/device_model.h"
#include "model_fixtures.h"
#include "op_check.h"
#include "ops/assemble.h"
#include "ops/losses.h"
#include "ops/project.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=LossesTest.*): VkTest fails any validation message.
class LossesTest : public VkTest {};

std::vector<double> randn(size_t n, uint32_t seed, double scale) { return randn_f32(n, seed, scale); }
std::vector<float> f32(const std::vector<double>& v) { return to_f32(v); }

TEST(LandmarkRef, GradientMatchesCentralDifferences) {
  const int64_t B = 2, V = 30;
  const std::vector<uint32_t> lm = {3, 7, 7, 29, 0};  // a repeated vertex on purpose
  auto X = randn(B * V * 3, 1, 10.0);
  const auto target = randn(B * lm.size() * 2, 2, 10.0);
  const std::vector<double> w = {1, 2, 20, 1, 0.5};
  std::vector<double> g;
  ops::ref::landmark_loss(B, V, X, lm, target, w, 0.7, g);
  std::vector<double> dummy;
  expect_gradient("X", X, g, [&](const std::vector<double>& x) {
    return ops::ref::landmark_loss(B, V, x, lm, target, w, 0.7, dummy);
  });
  // One vertex list per image (contour landmarks that follow each pose).
  const std::vector<uint32_t> per_image = {3, 7, 7, 29, 0, 4, 7, 12, 12, 1};
  ops::ref::landmark_loss(B, V, X, per_image, target, w, 0.7, g);
  expect_gradient("X (per-image vertices)", X, g, [&](const std::vector<double>& x) {
    return ops::ref::landmark_loss(B, V, x, per_image, target, w, 0.7, dummy);
  });
  EXPECT_THROW(ops::ref::landmark_loss(B, V, X, {1, 2, 3}, target, w, 0.7, g), InputError);
}

TEST(LandmarkWeights, PresetsAreWhatTheirNamesSay) {
  const auto u = ops::landmark_weights("uniform"), d = ops::landmark_weights("deep3d"),
             in = ops::landmark_weights("deep3d-inner");
  ASSERT_EQ(u.size(), 68u);
  for (int i = 0; i < 68; ++i) {
    EXPECT_EQ(u[size_t(i)], 1.0f);
    EXPECT_EQ(d[size_t(i)], (i >= 28 && i <= 30) || i >= 60 ? 20.0f : 1.0f) << i;
    EXPECT_EQ(in[size_t(i)], i <= 16 ? 0.0f : d[size_t(i)]) << i;  // no jaw contour
  }
  try {
    ops::landmark_weights("deep4d");
    ADD_FAILURE() << "an unknown preset must be refused";
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("deep3d-inner"), std::string::npos); }
}

TEST_F(LossesTest, LandmarkLossMatchesReferenceAccumulatesAndIsDeterministic) {
  const int64_t B = 5, V = 200;
  for (const bool per_image : {false, true}) {
    SCOPED_TRACE(per_image ? "a vertex list per image" : "one vertex list");
    const int64_t rows = per_image ? B : 1;
    std::vector<uint32_t> lm(size_t(rows * 68));
    for (int64_t b = 0; b < rows; ++b) {
      for (int i = 0; i < 68; ++i) lm[size_t(b * 68 + i)] = uint32_t((i * 37 + b * 11) % 190);
      lm[size_t(b * 68 + 10)] = lm[size_t(b * 68 + 11)];  // shared vertex: gradients add in a fixed order
    }
    const auto X = randn(B * V * 3, 3, 20.0), target = randn(B * 68 * 2, 4, 20.0), g0 = randn(B * V * 3, 5, 1.0);
    const auto wf = ops::landmark_weights("deep3d");
    const std::vector<double> w(wf.begin(), wf.end());
    std::vector<double> g_ref;
    const double loss_ref = ops::ref::landmark_loss(B, V, X, lm, target, w, 1.5, g_ref);
    Tensor tX = Tensor::from<float>(ctx(), f32(X), {B, V, 3}, "X");
    Tensor tl = per_image ? Tensor::from<uint32_t>(ctx(), lm, {B, 68}, "landmarks")
                          : Tensor::from<uint32_t>(ctx(), lm, {68}, "landmarks");
    Tensor tt = Tensor::from<float>(ctx(), f32(target), {B, 68, 2}, "target");
    Tensor tw = Tensor::from<float>(ctx(), wf, {68}, "weights");
    Tensor tg = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "gX");
    Tensor il = Tensor::empty(ctx(), {B}, DType::f32, "img_loss");
    Tensor loss = Tensor::empty(ctx(), {1}, DType::f32, "loss");
    vk::Recorder rec(ctx());
    rec.begin();
    ops::landmark_loss(rec, tX, tl, tt, tw, 1.5f, tg, il, loss);
    rec.end();
    tg.upload(f32(g0));
    rec.run();
    EXPECT_NEAR(loss.download<float>()[0], loss_ref, 1e-5 * loss_ref);
    const auto g = tg.download<float>();
    for (size_t i = 0; i < g.size(); ++i) ASSERT_NEAR(g[i], g0[i] + g_ref[i], 1e-5 * (1 + std::abs(g_ref[i]))) << i;
    tg.upload(f32(g0));
    rec.run();
    expect_same_bits("grad", g, tg.download<float>());
  }
}

}  // namespace
}  // namespace auface::test

namespace auface::test {
namespace {

void expect_photometric_loss_matches_reference(vk::Context& ctx, int64_t B, int64_t H, int64_t W,
                                               bool central_differences) {
  const int64_t n = B * H * W;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> I, T, mask, rast(4 * n, 0.0);
  for (int64_t i = 0; i < 3 * n; ++i) {
    I.push_back(float(u(rng)));
    T.push_back(float(u(rng)));
  }
  for (int64_t i = 0; i < n; ++i) {
    mask.push_back(float(u(rng) > 0.3 ? 1.0 : 0.5));
    rast[4 * i + 3] = u(rng) > 0.2 ? 7.0 : 0.0;  // covered or background
  }
  I[0] = T[0], I[1] = T[1], I[2] = T[2];  // one pixel with zero error: the eps keeps it finite
  std::vector<double> g_ref;
  const double L_ref = ops::ref::photometric_loss(I, T, mask, rast, 2.0, g_ref);
  std::vector<double> dummy;
  Fd o{1e-6, 1e-6, 5, 3};
  if (central_differences)
    expect_gradient(
        "I", I, g_ref,
        [&](const std::vector<double>& x) { return ops::ref::photometric_loss(x, T, mask, rast, 2.0, dummy); }, o);
  Tensor tI = Tensor::from<float>(ctx, f32(I), {B, H, W, 3}, "rendered");
  Tensor tT = Tensor::from<float>(ctx, f32(T), {B, H, W, 3}, "target");
  Tensor tM = Tensor::from<float>(ctx, f32(mask), {B, H, W}, "mask");
  Tensor tR = Tensor::from<float>(ctx, f32(rast), {B, H, W, 4}, "rast");
  Tensor tg = Tensor::empty(ctx, {B, H, W, 3}, DType::f32, "grad");
  Tensor loss = Tensor::empty(ctx, {1}, DType::f32, "loss");
  Tensor scratch = ops::make_photo_scratch(ctx, n);
  vk::Recorder rec(ctx);
  rec.begin();
  ops::photometric_loss(rec, tI, tT, tM, tR, 2.0f, tg, loss, scratch);
  rec.end();
  rec.run();
  EXPECT_NEAR(loss.download<float>()[0], L_ref, 1e-5 * L_ref);
  const auto g = tg.download<float>();
  for (size_t i = 0; i < g.size(); ++i) ASSERT_NEAR(g[i], g_ref[i], 1e-6) << i;
  const float L = loss.download<float>()[0];
  rec.run();
  expect_same_bits("grad", g, tg.download<float>());
  EXPECT_EQ(std::bit_cast<uint32_t>(L), std::bit_cast<uint32_t>(loss.download<float>()[0]));
}

// One workgroup (2 x 9 x 11 pixels, with the central differences) and several (2 x 37 x 41:
// 3 groups of 1024 pixels, the last one partial), each run twice for bit-identical results.
TEST_F(LossesTest, PhotometricLossMatchesReferenceAndItsDerivative) {
  for (const auto [B, H, W] : {std::array<int64_t, 3>{2, 9, 11}, std::array<int64_t, 3>{2, 37, 41}}) {
    SCOPED_TRACE(std::to_string(B) + "x" + std::to_string(H) + "x" + std::to_string(W));
    expect_photometric_loss_matches_reference(ctx(), B, H, W, H * W < 256);
  }
}

TEST_F(LossesTest, L2RegularizerMatchesItsFormula) {
  const int64_t B = 3, n = 50;
  const auto x = randn_f32(B * n, 6, 1.0), g0 = randn_f32(B * n, 7, 0.1);
  Tensor tx = Tensor::from<float>(ctx(), to_f32(x), {B, n}, "beta");
  Tensor tg = Tensor::from<float>(ctx(), to_f32(g0), {B, n}, "gbeta");
  Tensor loss = Tensor::empty(ctx(), {1}, DType::f32, "loss");
  Tensor scratch = ops::make_l2_reg_scratch(ctx(), B * n);
  vk::Recorder rec(ctx());
  rec.begin();
  ops::l2_reg(rec, tx, 0.5f, tg, loss, scratch);
  rec.end();
  rec.run();
  double want_loss = 0;
  std::vector<double> want_g(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    want_loss += 0.5 / B * x[i] * x[i];
    want_g[i] = g0[i] + 2 * 0.5 / B * x[i];
  }
  EXPECT_NEAR(loss.download<float>()[0], want_loss, 1e-5 * want_loss);
  expect_close(tg.download<float>(), want_g, 1e-6, "gbeta");
}

}  // namespace
}  // namespace auface::test
