// Vertex normals: finite differences, GPU vs reference, determinism.
#include <cmath>
#include <cstring>

#include "model_fixtures.h"
#include "op_check.h"
#include "ops/normals.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=NormalsTest.*): VkTest fails any validation message.
class NormalsTest : public VkTest {};

std::vector<double> jittered_positions(const model::FaceModel& m, int64_t B, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 0.1);
  std::vector<double> P;
  for (int64_t b = 0; b < B; ++b)
    for (float x : m.mean) P.push_back(float(x + g(rng)));
  return P;
}

TEST(NormalsRef, UnitLengthAndFacingTheCamera) {
  const auto& m = test_model();
  const auto P = jittered_positions(m, 1, 1);
  const auto N = ops::ref::normals_forward(m.triangles, 1, m.vertices, P);
  double z = 0;
  for (int64_t v = 0; v < m.vertices; ++v) {
    const double len = std::sqrt(N[3 * v] * N[3 * v] + N[3 * v + 1] * N[3 * v + 1] + N[3 * v + 2] * N[3 * v + 2]);
    ASSERT_NEAR(len, 1.0, 1e-12);
    z += N[3 * v + 2];
  }
  EXPECT_GT(z / m.vertices, 0.5);
}

TEST(NormalsRef, BackwardMatchesCentralDifferences) {
  const auto& m = test_model();
  const int64_t B = 2;
  auto P = jittered_positions(m, B, 2);
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> w(P.size());
  for (auto& x : w) x = g(rng);
  const auto gP = ops::ref::normals_backward(m.triangles, B, m.vertices, P, w);
  auto loss = [&](const std::vector<double>& X) {
    return dot(w, ops::ref::normals_forward(m.triangles, B, m.vertices, X));
  };
  EXPECT_GT(expect_gradient("P", P, gP, loss, {1e-6, 1e-5, 37}), 10u);
}

TEST_F(NormalsTest, NormalsMatchReferenceAndAreDeterministic) {
  const auto& m = test_model();
  const int64_t B = 3, V = m.vertices;
  const auto P = jittered_positions(m, B, 4);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> gN(P.size());
  for (auto& x : gN) x = float(g(rng));
  auto f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  const auto topo = ops::make_vertex_triangles(ctx(), m.triangles, V);
  Tensor tP = Tensor::from<float>(ctx(), f32(P), {B, V, 3}, "P");
  Tensor tN = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "N");
  Tensor tgN = Tensor::from<float>(ctx(), f32(gN), {B, V, 3}, "gN");
  Tensor tgP = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "gP");
  const auto scratch = ops::make_normals_scratch(ctx(), B, topo);
  const Tensor face = ops::make_face_normals(ctx(), B, topo);
  vk::Recorder rec(ctx());
  rec.begin();
  ops::normals_forward(rec, topo, tP, face, tN);
  ops::normals_backward(rec, topo, tP, face, tgN, tgP, scratch);
  rec.end();
  rec.run();
  const auto N_ref = ops::ref::normals_forward(m.triangles, B, V, P);
  const auto gP_ref = ops::ref::normals_backward(m.triangles, B, V, P, gN);
  const auto N = tN.download<float>(), gP = tgP.download<float>();
  expect_close(N, N_ref, 1e-5, "N");  // unit normals: scale 1
  expect_close(gP, gP_ref, 1e-4, "gP");
  expect_rerun_identical(rec, {&tN, &tgP});
  // The camera-from-image frame: out = F n, so the backward is the plain one applied to F gN.
  rec.begin();
  ops::normals_backward(rec, topo, tP, face, tgN, tgP, scratch, ops::NormalFrame::CameraFromImage);
  rec.end();
  rec.run();
  std::vector<double> FgN = gN;
  for (size_t i = 0; i < FgN.size(); i += 3) {
    FgN[i] = -FgN[i];
    FgN[i + 2] = -FgN[i + 2];
  }
  const auto flipped_ref = ops::ref::normals_backward(m.triangles, B, V, P, FgN);
  const auto flipped = tgP.download<float>();
  expect_close(flipped, flipped_ref, 1e-4, "gP (camera frame)");
}

// Normals computed from image-space positions (y mirrored) come back in the camera frame:
// the same as the normals of the camera-frame positions. Front faces point at the camera.
TEST_F(NormalsTest, NormalsFromImageSpaceAreCameraFrameNormals) {
  const auto& m = test_model();
  const int64_t V = m.vertices;
  std::vector<float> cam(m.mean.begin(), m.mean.end()), img(cam.size());
  for (int64_t v = 0; v < V; ++v) {  // image space: u = 4 x + 50, v = 60 - 4 y, depth = 4 z
    img[3 * v] = 4 * cam[3 * v] + 50;
    img[3 * v + 1] = 60 - 4 * cam[3 * v + 1];
    img[3 * v + 2] = 4 * cam[3 * v + 2];
  }
  const auto topo = ops::make_vertex_triangles(ctx(), m.triangles, V);
  Tensor tc = Tensor::from<float>(ctx(), cam, {1, V, 3}, "camera"),
         ti = Tensor::from<float>(ctx(), img, {1, V, 3}, "image");
  Tensor nc = Tensor::empty(ctx(), {1, V, 3}, DType::f32, "nc"), ni = Tensor::empty(ctx(), {1, V, 3}, DType::f32, "ni");
  const Tensor fc = ops::make_face_normals(ctx(), 1, topo), fi = ops::make_face_normals(ctx(), 1, topo);
  vk::Recorder rec(ctx());
  rec.begin();
  ops::normals_forward(rec, topo, tc, fc, nc);
  ops::normals_forward(rec, topo, ti, fi, ni, ops::NormalFrame::CameraFromImage);
  rec.end();
  rec.run();
  const auto a = nc.download<float>(), b = ni.download<float>();
  double z = 0;
  for (size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], 1e-5) << i;
  for (int64_t v = 0; v < V; ++v) z += b[3 * v + 2];
  EXPECT_GT(z / V, 0.5);
}

}  // namespace
}  // namespace auface::test
