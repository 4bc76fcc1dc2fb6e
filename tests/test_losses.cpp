// Landmark loss, regulariser, Adam, and an end-to-end landmark fit through assembly and
// projection, all on the GPU in one resubmitted command buffer per step.
#include <cmath>
#include <cstring>

#include "model/device_model.h"
#include "model_fixtures.h"
#include "ops/assemble.h"
#include "ops/losses.h"
#include "ops/project.h"
#include "vk_test.h"

namespace auface::test {
namespace {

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
  for (size_t i = 0; i < X.size(); ++i) {
    auto a = X, b = X;
    a[i] += 1e-6;
    b[i] -= 1e-6;
    const double fd = (ops::ref::landmark_loss(B, V, a, lm, target, w, 0.7, dummy) -
                       ops::ref::landmark_loss(B, V, b, lm, target, w, 0.7, dummy)) / 2e-6;
    ASSERT_NEAR(g[i], fd, 1e-6 * (1 + std::abs(fd))) << i;
  }
}

TEST_F(VkTest, LandmarkLossMatchesReferenceAccumulatesAndIsDeterministic) {
  const int64_t B = 5, V = 200;
  std::vector<uint32_t> lm(68);
  for (int i = 0; i < 68; ++i) lm[i] = (i * 37) % 190;
  lm[10] = lm[11];  // shared vertex: gradients add in a fixed order
  const auto X = randn(B * V * 3, 3, 20.0), target = randn(B * 68 * 2, 4, 20.0), g0 = randn(B * V * 3, 5, 1.0);
  const auto wf = ops::landmark_weights("deep3d");
  const std::vector<double> w(wf.begin(), wf.end());
  std::vector<double> g_ref;
  const double loss_ref = ops::ref::landmark_loss(B, V, X, lm, target, w, 1.5, g_ref);
  Tensor tX = Tensor::from<float>(ctx(), f32(X), {B, V, 3}, "X");
  Tensor tl = Tensor::from<uint32_t>(ctx(), lm, {68}, "landmarks");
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
  const auto again = tg.download<float>();
  EXPECT_EQ(0, std::memcmp(g.data(), again.data(), g.size() * 4));
}

TEST_F(VkTest, L2RegularizerAndAdamMatchTheirFormulas) {
  const int64_t B = 3, n = 50;
  const auto x = randn(B * n, 6, 1.0), g0 = randn(B * n, 7, 0.1);
  Tensor tx = Tensor::from<float>(ctx(), f32(x), {B, n}, "beta");
  Tensor tg = Tensor::from<float>(ctx(), f32(g0), {B, n}, "gbeta");
  Tensor loss = Tensor::empty(ctx(), {1}, DType::f32, "loss");
  Tensor scratch = Tensor::empty(ctx(), {ops::l2_reg_scratch_elements(B * n)}, DType::f32, "scratch");
  Tensor m = Tensor::empty(ctx(), {B, n}, DType::f32, "m"), v = Tensor::empty(ctx(), {B, n}, DType::f32, "v");
  m.fill(0.0f);
  v.fill(0.0f);
  ops::AdamOptions opt;
  opt.lr = 0.01f;
  opt.weight_decay = 0.1f;
  opt.lr_pattern = {1.0f, 2.0f};
  vk::Recorder rec(ctx());
  rec.begin();
  ops::l2_reg(rec, tx, 0.5f, tg, loss, scratch);
  ops::adam_step(rec, tx, tg, m, v, opt, 1);
  rec.end();
  rec.run();
  double want_loss = 0;
  std::vector<double> p = x;
  for (size_t i = 0; i < x.size(); ++i) {
    want_loss += 0.5 / B * x[i] * x[i];
    const double g = g0[i] + 2 * 0.5 / B * x[i];
    const double mm = 0.1 * g, vv = 0.001 * g * g;
    const double lr = 0.01 * (i % 2 ? 2.0 : 1.0);
    p[i] -= lr * ((mm / 0.1) / (std::sqrt(vv / 0.001) + 1e-8) + 0.1 * x[i]);
  }
  EXPECT_NEAR(loss.download<float>()[0], want_loss, 1e-5 * want_loss);
  const auto got = tx.download<float>();
  for (size_t i = 0; i < got.size(); ++i) ASSERT_NEAR(got[i], p[i], 1e-5) << i;
}

// Projected Adam: the step, then a clamp to [lower, upper] (the fit's non-negative alpha).
TEST_F(VkTest, AdamBoundsClampTheStep) {
  const int64_t n = 64;
  const auto x = randn(n, 11, 0.5), g0 = randn(n, 12, 1.0);
  Tensor tx = Tensor::from<float>(ctx(), f32(x), {n}, "alpha");
  Tensor tg = Tensor::from<float>(ctx(), f32(g0), {n}, "galpha");
  Tensor m = Tensor::empty(ctx(), {n}, DType::f32, "m"), v = Tensor::empty(ctx(), {n}, DType::f32, "v");
  m.fill(0.0f);
  v.fill(0.0f);
  ops::AdamOptions opt;
  opt.lr = 0.1f;
  opt.lower = 0.0f;
  opt.upper = 0.6f;
  vk::Recorder rec(ctx());
  rec.begin();
  ops::adam_step(rec, tx, tg, m, v, opt, 1);
  rec.end();
  rec.run();
  const auto got = tx.download<float>();
  int clamped_low = 0, clamped_high = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const double g = g0[i], step = 0.1 * (0.1 * g / 0.1) / (std::sqrt(0.001 * g * g / 0.001) + 1e-8);
    const double want = std::clamp(x[i] - step, 0.0, 0.6);
    clamped_low += want == 0.0;
    clamped_high += want == 0.6;
    ASSERT_NEAR(got[i], want, 1e-6) << i;
  }
  EXPECT_GT(clamped_low, 5);  // the random start covers both bounds
  EXPECT_GT(clamped_high, 2);
  opt.lower = 1.0f;
  rec.begin();
  EXPECT_THROW(ops::adam_step(rec, tx, tg, m, v, opt, 1), InputError);
}

// Landmarks of a face with known identity, AUs and pose; fit pose, beta and alpha from the
// mean face with Adam: forward, loss, backward and the update are one recording,
// resubmitted every step; the host reads back nothing until the end.
TEST_F(VkTest, LandmarkFitRecoversTheProjectedLandmarks) {
  const auto& fm = test_model();
  const auto dm = model::upload_model(ctx(), fm);
  const int64_t B = 2, N = dm.N, K = dm.K, M = dm.M, V = dm.V;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> beta_gt, alpha_gt, eta, pose_gt;
  for (int64_t i = 0; i < B * N; ++i) beta_gt.push_back(float(1.5 * u(rng)));
  for (int64_t i = 0; i < B * K; ++i) alpha_gt.push_back(float(0.5 + 0.5 * u(rng)));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < K * M; ++i) eta.push_back(fm.au_template_weights[i]);
  for (int64_t b = 0; b < B; ++b)
    for (double x : {0.15 * u(rng), 0.4 * u(rng), 0.1 * u(rng), 9.0 + u(rng), 112 + 5 * u(rng), 112 + 5 * u(rng)})
      pose_gt.push_back(float(x));
  const auto S_gt = ops::ref::assemble_forward(fm, B, beta_gt, eta, alpha_gt);
  const ops::Center center = ops::model_center(fm.mean, fm.landmarks);
  const auto X_gt = ops::ref::project_forward(B, V, pose_gt, S_gt, center);
  std::vector<float> target;
  for (int64_t b = 0; b < B; ++b)
    for (uint32_t l : fm.landmarks)
      for (int c = 0; c < 2; ++c) target.push_back(float(X_gt[(b * V + l) * 3 + c]));

  Tensor beta = Tensor::empty(ctx(), {B, N}, DType::f32, "beta"), alpha = Tensor::empty(ctx(), {B, K}, DType::f32, "alpha");
  Tensor teta = Tensor::from<float>(ctx(), f32(eta), {B, K, M}, "eta");
  Tensor pose = Tensor::empty(ctx(), {B, 6}, DType::f32, "pose");
  beta.fill(0.0f);
  alpha.fill(0.0f);
  pose.upload(std::vector<float>{0, 0, 0, 8, 112, 112, 0, 0, 0, 8, 112, 112});
  Tensor S = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "S"), X = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "X");
  Tensor gX = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "gX"), gS = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "gS");
  Tensor gbeta = Tensor::empty(ctx(), {B, N}, DType::f32, "gbeta"), geta = Tensor::empty(ctx(), {B, K, M}, DType::f32, "geta");
  Tensor galpha = Tensor::empty(ctx(), {B, K}, DType::f32, "galpha"), gpose = Tensor::empty(ctx(), {B, 6}, DType::f32, "gpose");
  Tensor tl = Tensor::from<uint32_t>(ctx(), fm.landmarks, {68}, "landmarks");
  Tensor tt = Tensor::from<float>(ctx(), target, {B, 68, 2}, "target");
  Tensor tw = Tensor::from<float>(ctx(), ops::landmark_weights("uniform"), {68}, "weights");
  Tensor il = Tensor::empty(ctx(), {B}, DType::f32, "img_loss"), loss = Tensor::empty(ctx(), {1}, DType::f32, "loss");
  Tensor reg_loss = Tensor::empty(ctx(), {1}, DType::f32, "reg");
  Tensor reg_scratch = Tensor::empty(ctx(), {ops::l2_reg_scratch_elements(B * N)}, DType::f32, "reg scratch");
  Tensor pscratch = Tensor::empty(ctx(), {B, 11}, DType::f32, "project scratch");
  const auto ascratch = ops::make_assemble_scratch(ctx(), ops::assemble_dims(dm, beta));
  struct Moments {
    Tensor m, v;
  };
  auto moments = [&](const Tensor& t) {
    Moments mo{Tensor::empty(ctx(), t.shape(), DType::f32, t.name() + ".m"), Tensor::empty(ctx(), t.shape(), DType::f32, t.name() + ".v")};
    mo.m.fill(0.0f);
    mo.v.fill(0.0f);
    return mo;
  };
  const Moments mb = moments(beta), ma = moments(alpha), mp = moments(pose);
  ops::AdamOptions ob, oa, op;
  ob.lr = 0.05f;
  oa.lr = 0.02f;
  op.lr = 0.02f;
  op.lr_pattern = {1, 1, 1, 5, 50, 50};  // radians, pixels per cm, pixels
  const int steps = 300;
  // Adam's step number enters through push constants, so each step is its own small
  // recording made once; steps are independent of the host otherwise.
  vk::Recorder rec(ctx());
  for (int t = 1; t <= steps; ++t) {
    const float decay = 0.02f + 0.98f * 0.5f * (1.0f + std::cos(3.14159265f * (t - 1) / steps));  // cosine schedule
    ops::AdamOptions sb = ob, sa = oa, sp = op;
    sb.lr *= decay;
    sa.lr *= decay;
    sp.lr *= decay;
    rec.begin();
    rec.fill(gX, 0);
    ops::assemble_forward(rec, dm, beta, teta, alpha, S);
    ops::project_forward(rec, pose, S, center, X);
    ops::landmark_loss(rec, X, tl, tt, tw, 1.0f, gX, il, loss);
    ops::project_backward(rec, pose, S, center, gX, gS, gpose, pscratch);
    ops::assemble_backward(rec, dm, teta, alpha, gS, gbeta, geta, galpha, ascratch);
    ops::l2_reg(rec, beta, 1e-3f, gbeta, reg_loss, reg_scratch);
    ops::adam_step(rec, beta, gbeta, mb.m, mb.v, sb, t);
    ops::adam_step(rec, alpha, galpha, ma.m, ma.v, sa, t);
    ops::adam_step(rec, pose, gpose, mp.m, mp.v, sp, t);
    rec.end();
    rec.run();
  }
  // Final landmark error from a fresh forward pass.
  rec.begin();
  rec.fill(gX, 0);
  ops::assemble_forward(rec, dm, beta, teta, alpha, S);
  ops::project_forward(rec, pose, S, center, X);
  ops::landmark_loss(rec, X, tl, tt, tw, 1.0f, gX, il, loss);
  rec.end();
  rec.run();
  const double mse = loss.download<float>()[0];
  RecordProperty("landmark_rmse_px", std::to_string(std::sqrt(mse)));
  EXPECT_LT(std::sqrt(mse), 0.5) << "landmark RMSE in pixels after " << steps << " steps";
}

}  // namespace
}  // namespace auface::test

namespace auface::test {
namespace {

TEST_F(VkTest, PhotometricLossMatchesReferenceAndItsDerivative) {
  const int64_t B = 2, H = 9, W = 11, n = B * H * W;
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
  for (int64_t i = 3; i < 3 * n; i += 5) {
    auto a = I, b = I;
    a[i] += 1e-6;
    b[i] -= 1e-6;
    const double fd = (ops::ref::photometric_loss(a, T, mask, rast, 2.0, dummy) -
                       ops::ref::photometric_loss(b, T, mask, rast, 2.0, dummy)) / 2e-6;
    ASSERT_NEAR(g_ref[i], fd, 1e-6 * (1 + std::abs(fd))) << i;
  }
  Tensor tI = Tensor::from<float>(ctx(), f32(I), {B, H, W, 3}, "rendered");
  Tensor tT = Tensor::from<float>(ctx(), f32(T), {B, H, W, 3}, "target");
  Tensor tM = Tensor::from<float>(ctx(), f32(mask), {B, H, W}, "mask");
  Tensor tR = Tensor::from<float>(ctx(), f32(rast), {B, H, W, 4}, "rast");
  Tensor tg = Tensor::empty(ctx(), {B, H, W, 3}, DType::f32, "grad");
  Tensor loss = Tensor::empty(ctx(), {1}, DType::f32, "loss");
  Tensor scratch = Tensor::empty(ctx(), {ops::photo_scratch_elements(n)}, DType::f32, "scratch");
  vk::Recorder rec(ctx());
  rec.begin();
  ops::photometric_loss(rec, tI, tT, tM, tR, 2.0f, tg, loss, scratch);
  rec.end();
  rec.run();
  EXPECT_NEAR(loss.download<float>()[0], L_ref, 1e-5 * L_ref);
  const auto g = tg.download<float>();
  for (size_t i = 0; i < g.size(); ++i) ASSERT_NEAR(g[i], g_ref[i], 1e-6) << i;
}

}  // namespace
}  // namespace auface::test
