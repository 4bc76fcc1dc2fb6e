// Rasterisation and interpolation against a brute-force double-precision reference.
#include <cmath>
#include <cstring>

#include "model_fixtures.h"
#include "op_check.h"
#include "ops/project.h"
#include "ops/raster.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=RasterTest.*): VkTest fails any validation message.
class RasterTest : public VkTest {};

std::vector<float> f32(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }

struct Rendered {
  std::vector<float> rast, image;
};

Rendered render(vk::Context& ctx, const std::vector<double>& X, int64_t B, int64_t V, const std::vector<uint32_t>& tris,
                const ops::RasterOptions& o, const std::vector<double>& attr, int64_t C) {
  Tensor tX = Tensor::from<float>(ctx, f32(X), {B, V, 3}, "X");
  Tensor tT = Tensor::from<uint32_t>(ctx, tris, {int64_t(tris.size() / 3), 3}, "triangles");
  Tensor z = Tensor::empty(ctx, {B, o.height, o.width}, DType::u64, "zbuf");
  Tensor r = Tensor::empty(ctx, {B, o.height, o.width, 4}, DType::f32, "rast");
  Tensor a = Tensor::from<float>(ctx, f32(attr), {B, V, C}, "attr");
  Tensor img = Tensor::empty(ctx, {B, o.height, o.width, C}, DType::f32, "image");
  vk::Recorder rec(ctx);
  rec.begin();
  ops::rasterize(rec, tX, tT, o, z, r);
  ops::interpolate(rec, a, r, tT, img);
  rec.end();
  rec.run();
  return Rendered{r.download<float>(), img.download<float>()};
}

std::vector<double> project_test_face(const model::FaceModel& m, int64_t B, double yaw, double size) {
  std::vector<double> S, pose;
  for (int64_t b = 0; b < B; ++b) {
    for (float x : m.mean) S.push_back(x);
    for (double x : {0.1 * b, yaw + 0.2 * b, 0.05 * b, size / 22.0, size / 2, size / 2}) pose.push_back(x);
  }
  return ops::ref::project_forward(B, m.vertices, pose, S, ops::model_center(m.mean, m.landmarks));
}

TEST_F(RasterTest, RasterizeAndInterpolateMatchReference) {
  const auto& m = test_model();
  const int64_t B = 2, V = m.vertices, C = 3;
  ops::RasterOptions o;
  o.width = 64;
  o.height = 48;
  const auto X = project_test_face(m, B, 0.3, 56);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> attr(B * V * C);
  for (auto& a : attr) a = float(u(rng));
  const auto got = render(ctx(), X, B, V, m.triangles, o, attr, C);
  const auto X32 = [&] {
    auto v = f32(X);
    return std::vector<double>(v.begin(), v.end());
  }();
  const auto rast = ops::ref::rasterize(B, V, X32, m.triangles, o);
  const auto img = ops::ref::interpolate(B, V, C, attr, rast, m.triangles, o);
  const int64_t P = B * o.width * o.height;
  int64_t covered = 0, mismatched = 0;
  for (int64_t i = 0; i < P; ++i) {
    covered += rast[4 * i + 3] > 0;
    if (got.rast[4 * i + 3] != float(rast[4 * i + 3])) {
      ++mismatched;  // a pixel centre on a shared edge: float and double may pick different neighbours
      continue;
    }
    if (rast[4 * i + 3] == 0) continue;
    ASSERT_NEAR(got.rast[4 * i], rast[4 * i], 1e-4) << i;
    ASSERT_NEAR(got.rast[4 * i + 1], rast[4 * i + 1], 1e-4) << i;
    ASSERT_NEAR(got.rast[4 * i + 2], rast[4 * i + 2], 1e-3) << i;
    for (int64_t c = 0; c < C; ++c) ASSERT_NEAR(got.image[i * C + c], img[i * C + c], 1e-4) << i;
  }
  EXPECT_GT(covered, P / 4) << "the face should cover a good part of the image";
  EXPECT_LE(mismatched, P / 200) << "triangle ids differ on " << mismatched << " of " << P << " pixels";
  // Deterministic: the same inputs give the same bits.
  const auto again = render(ctx(), X, B, V, m.triangles, o, attr, C);
  expect_same_bits("rast", got.rast, again.rast);
}

TEST_F(RasterTest, BackFacesAreCulledAndNearestSurfaceWins) {
  const auto& m = test_model();
  const int64_t V = m.vertices;
  ops::RasterOptions o;
  o.width = o.height = 32;
  const auto back = project_test_face(m, 1, 3.14159265, 30);  // seen from behind
  const std::vector<double> attr(V, 1.0);
  auto coverage = [&](const Rendered& r) {
    int64_t n = 0;
    for (size_t i = 3; i < r.rast.size(); i += 4) n += r.rast[i] > 0;
    return n;
  };
  EXPECT_EQ(coverage(render(ctx(), back, 1, V, m.triangles, o, attr, 1)), 0);
  o.cull_back_faces = false;
  EXPECT_GT(coverage(render(ctx(), back, 1, V, m.triangles, o, attr, 1)), 50);
  // Two overlapping triangles: the nearer (larger depth) one wins regardless of order.
  const std::vector<double> X = {2, 2, 1, 2, 30, 1, 30, 2, 1,   // far: depth 1
                                 2, 2, 5, 2, 30, 5, 30, 2, 5};  // near: depth 5
  const std::vector<uint32_t> tris = {0, 1, 2, 3, 4, 5};
  o.cull_back_faces = false;
  const auto r = render(ctx(), X, 1, 6, tris, o, std::vector<double>(6, 0.0), 1);
  EXPECT_EQ(r.rast[4 * (5 * 32 + 5) + 3], 2.0f) << "triangle 1 (id 2) is nearer";
  EXPECT_NEAR(r.rast[4 * (5 * 32 + 5) + 2], 5.0f, 1e-5);
}

TEST_F(RasterTest, OffscreenAndDegenerateTrianglesAreHarmless) {
  ops::RasterOptions o;
  o.width = o.height = 16;
  o.cull_back_faces = false;
  const std::vector<double> X = {-100, -100, 1, -50, -100, 1, -100, -50, 1,   // off screen
                                 5,    5,    1, 5,   5,    1, 5,    5,   1,   // a point
                                 1,    1,    1, 15,  1,    1, NAN,  15,  1};  // NaN vertex
  const std::vector<uint32_t> tris = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  const auto r = render(ctx(), X, 1, 9, tris, o, std::vector<double>(9, 1.0), 1);
  for (size_t i = 3; i < r.rast.size(); i += 4) ASSERT_EQ(r.rast[i], 0.0f);
}

}  // namespace
}  // namespace auface::test

namespace auface::test {
namespace {

struct Scene {
  int64_t B = 2, V = 0, C = 3;
  ops::RasterOptions o;
  std::vector<double> X, attr, rast, w;
};

Scene make_scene() {
  const auto& m = test_model();
  Scene s;
  s.V = m.vertices;
  s.o.width = 40;
  s.o.height = 36;
  const auto X = project_test_face(m, s.B, 0.2, 36);
  for (double x : X) s.X.push_back(float(x));
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int64_t i = 0; i < s.B * s.V * s.C; ++i) s.attr.push_back(float(g(rng)));
  s.rast = ops::ref::rasterize(s.B, s.V, s.X, m.triangles, s.o);
  for (int64_t i = 0; i < s.B * s.o.width * s.o.height * s.C; ++i) s.w.push_back(float(g(rng)));
  return s;
}

TEST(InterpolateRef, BackwardMatchesCentralDifferences) {
  const auto& m = test_model();
  Scene s = make_scene();
  std::vector<double> ga, gx;
  ops::ref::interpolate_backward(s.B, s.V, s.C, s.attr, s.X, s.rast, m.triangles, s.o, s.w, ga, gx);
  auto loss = [&](const std::vector<double>& attr, const std::vector<double>& X) {
    return dot(s.w, ops::ref::interpolate_at(s.B, s.V, s.C, attr, X, s.rast, m.triangles, s.o));
  };
  Fd ox{1e-5, 1e-5, 7};
  ox.skip = [](size_t i) { return i % 3 == 2; };  // depth has no gradient here
  EXPECT_GT(expect_gradient(
                "X", s.X, gx, [&](const std::vector<double>& X) { return loss(s.attr, X); }, ox),
            20u);
  expect_gradient("attr", s.attr, ga, [&](const std::vector<double>& a) { return loss(a, s.X); }, {1e-5, 1e-6, 11});
}

TEST_F(RasterTest, InterpolateBackwardMatchesReferenceAndIsDeterministic) {
  const auto& m = test_model();
  Scene s = make_scene();
  auto f = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  const int64_t B = s.B, V = s.V, C = s.C, H = s.o.height, W = s.o.width;
  Tensor tX = Tensor::from<float>(ctx(), f(s.X), {B, V, 3}, "X");
  Tensor tT = Tensor::from<uint32_t>(ctx(), m.triangles, {m.triangle_count(), 3}, "triangles");
  Tensor z = Tensor::empty(ctx(), {B, H, W}, DType::u64, "zbuf");
  Tensor r = Tensor::empty(ctx(), {B, H, W, 4}, DType::f32, "rast");
  Tensor a = Tensor::from<float>(ctx(), f(s.attr), {B, V, C}, "attr");
  Tensor g = Tensor::from<float>(ctx(), f(s.w), {B, H, W, C}, "g_out");
  Tensor ga = Tensor::empty(ctx(), {B, V, C}, DType::f32, "g_attr");
  Tensor gx = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "gX");
  const auto scratch = ops::make_interpolate_scratch(ctx(), B, V, C);
  vk::Recorder rec(ctx());
  rec.begin();
  rec.fill(gx, 0);
  ops::rasterize(rec, tX, tT, s.o, z, r);
  ops::interpolate_backward(rec, {a, tX, r, tT}, g, ga, gx, scratch);
  rec.end();
  rec.run();
  // Reference on the GPU's own visibility (edge pixels may legitimately differ from double).
  std::vector<double> rast_gpu;
  for (float x : r.download<float>()) rast_gpu.push_back(x);
  std::vector<double> ga_ref, gx_ref;
  ops::ref::interpolate_backward(B, V, C, s.attr, s.X, rast_gpu, m.triangles, s.o, s.w, ga_ref, gx_ref);
  const auto ga_gpu = ga.download<float>(), gx_gpu = gx.download<float>();
  expect_close(ga_gpu, ga_ref, 1e-5, "g_attr");
  expect_close(gx_gpu, gx_ref, 1e-4, "gX");
  rec.run();
  expect_same_bits("gX", gx_gpu, gx.download<float>());
}

}  // namespace
}  // namespace auface::test
