// Rigid transform + weak perspective (Eq. 11): conventions, finite differences, GPU vs
// reference, determinism.
#include <cmath>
#include <cstring>

#include "op_check.h"
#include "ops/project.h"
#include "vk_test.h"

namespace auface::test {
namespace {

std::vector<double> random_vec(size_t n, uint32_t seed, double scale) { return randn_f32(n, seed, scale); }

std::vector<double> random_pose(int64_t B, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ang(-0.6, 0.6), sc(5, 15), tr(50, 150);
  std::vector<double> p;
  for (int64_t b = 0; b < B; ++b)
    for (double x : {ang(rng), ang(rng), ang(rng), sc(rng), tr(rng), tr(rng)}) p.push_back(float(x));
  return p;
}

TEST(ProjectRef, ConventionsArePinned) {
  // Identity pose: u = x, v = -y (image y down), depth = z.
  const std::vector<double> S = {1.0, 2.0, 3.0};
  auto X = ops::ref::project_forward(1, 1, {0, 0, 0, 1, 0, 0}, S);
  EXPECT_DOUBLE_EQ(X[0], 1.0);
  EXPECT_DOUBLE_EQ(X[1], -2.0);
  EXPECT_DOUBLE_EQ(X[2], 3.0);
  const std::vector<double> nose = {0.0, 0.0, 10.0};
  // Positive yaw: the nose moves to the image right (the subject turns to their left).
  EXPECT_GT(ops::ref::project_forward(1, 1, {0, 0.3, 0, 1, 0, 0}, nose)[0], 1.0);
  // Positive pitch: the nose moves down in the image (a nod).
  EXPECT_GT(ops::ref::project_forward(1, 1, {0.3, 0, 0, 1, 0, 0}, nose)[1], 1.0);
  // Positive roll: a point on the subject's left (+x) moves up in the image.
  EXPECT_LT(ops::ref::project_forward(1, 1, {0, 0, 0.3, 1, 0, 0}, {5.0, 0.0, 0.0})[1], -1.0);
  // The head turns about the centre c: c itself lands on (tx, ty) whatever the rotation.
  const auto at_c = ops::ref::project_forward(1, 1, {0.3, -0.5, 0.2, 7, 100, 90}, {1.0, 2.0, 9.0}, {1.0f, 2.0f, 9.0f});
  EXPECT_NEAR(at_c[0], 100.0, 1e-12);
  EXPECT_NEAR(at_c[1], 90.0, 1e-12);
  // R is a rotation.
  const auto R = ops::ref::rotation(0.4, -0.7, 0.2);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += R[3 * i + k] * R[3 * j + k];
      EXPECT_NEAR(d, i == j ? 1.0 : 0.0, 1e-12);
    }
}

TEST(ProjectRef, BackwardMatchesCentralDifferences) {
  const int64_t B = 2, V = 17;
  auto pose = random_pose(B, 3);
  auto S = random_vec(B * V * 3, 4, 5.0);
  const auto w = random_vec(B * V * 3, 5, 1.0);
  const ops::Center c = {0.5f, -1.0f, 8.0f};
  std::vector<double> gS, gpose;
  ops::ref::project_backward(B, V, pose, S, w, gS, gpose, c);
  auto loss = [&](const std::vector<double>& p, const std::vector<double>& s) {
    return dot(w, ops::ref::project_forward(B, V, p, s, c));
  };
  expect_gradient("pose", pose, gpose, [&](const std::vector<double>& p) { return loss(p, S); });
  expect_gradient("S", S, gS, [&](const std::vector<double>& s) { return loss(pose, s); }, {1e-6, 1e-6, 5});
}

TEST_F(VkTest, ProjectMatchesReferenceAndIsDeterministic) {
  const int64_t B = 3, V = 1000;
  const auto pose = random_pose(B, 7);
  const auto S = random_vec(B * V * 3, 8, 5.0);
  const auto gX = random_vec(B * V * 3, 9, 1.0);
  auto f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  Tensor tp = Tensor::from<float>(ctx(), f32(pose), {B, 6}, "pose");
  Tensor tS = Tensor::from<float>(ctx(), f32(S), {B, V, 3}, "S");
  Tensor tX = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "X");
  Tensor tgX = Tensor::from<float>(ctx(), f32(gX), {B, V, 3}, "gX");
  Tensor tgS = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "gS");
  Tensor tgp = Tensor::empty(ctx(), {B, 6}, DType::f32, "gpose");
  Tensor scratch = ops::make_project_scratch(ctx(), B);
  const ops::Center c = {0.25f, 1.5f, 9.0f};
  vk::Recorder rec(ctx());
  rec.begin();
  ops::project_forward(rec, tp, tS, c, tX);
  ops::project_backward(rec, tp, tS, c, tgX, tgS, tgp, scratch);
  rec.end();
  rec.run();
  const auto X = ops::ref::project_forward(B, V, pose, S, c);
  std::vector<double> gS, gpose;
  ops::ref::project_backward(B, V, pose, S, gX, gS, gpose, c);
  expect_close(tX.download<float>(), X, 1e-6, "X");
  expect_close(tgS.download<float>(), gS, 1e-6, "gS");
  expect_close(tgp.download<float>(), gpose, 2e-5, "gpose");
  expect_rerun_identical(rec, {&tX, &tgS, &tgp});
}

}  // namespace
}  // namespace auface::test
