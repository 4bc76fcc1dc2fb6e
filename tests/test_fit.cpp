// Analysis-by-synthesis fitting: a face rendered from known parameters is fitted from the
// mean face (landmarks, then photometric), on the GPU end to end.
#include <cmath>

#include <Eigen/Dense>

#include "fit/fitter.h"
#include "fit/landmark_solver.h"
#include "model_fixtures.h"
#include "shape_metrics.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=FitTest.*): VkTest fails any validation message.
class FitTest : public VkTest {};

struct Target {
  render::FaceParams gt;
  io::Image image;
  std::vector<float> landmarks, coverage, shape;
};

// A face rendered from random parameters; `beta` (if given) fixes the identity, `yaw` the head turn.
Target make_target(vk::Context& ctx, const model::FaceModel& m, int64_t size, uint32_t seed,
                   const std::vector<float>* beta = nullptr, float yaw = 0.35f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  Target t;
  t.gt = render::default_params(m, size);
  for (auto& b : t.gt.beta) b = 1.5f * u(rng);  // within +-2 sigma
  if (beta) t.gt.beta = *beta;
  for (int k : {0, 3}) t.gt.alpha[k] = 0.6f + 0.3f * u(rng);  // a few AUs active
  t.gt.pose[1] = yaw;                                         // 20 degrees by default
  t.gt.pose[0] = 0.05f;
  t.gt.pose[4] += 2.0f;
  for (auto& d : t.gt.delta) d = 0.5f * u(rng);
  ops::RasterOptions o;
  o.width = o.height = size;
  render::FaceRenderer r(ctx, m, 1, o);
  r.render({t.gt});
  t.image = r.image(0, {0.2f, 0.3f, 0.4f});  // a coloured background the fit must ignore
  t.landmarks = r.landmarks_2d(0);
  t.coverage = r.coverage(0);
  t.shape = r.shape(0);
  return t;
}

// PSNR in dB over the pixels the target face covers.
double masked_psnr(const io::Image& a, const io::Image& b, const std::vector<float>& mask) {
  double se = 0, n = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] == 0) continue;
    for (int c = 0; c < 3; ++c) {
      const double d = a.pixels[3 * i + c] - b.pixels[3 * i + c];
      se += d * d;
      n += 1;
    }
  }
  return 10 * std::log10(1.0 / (se / n));
}

// Mean vertex distance after the best similarity alignment (Umeyama), in model units.
// A renderer on another renderer's device model (no second upload) draws the same pixels, and
// a device model of another model is refused.
TEST_F(FitTest, RendererOnASharedDeviceModelDrawsTheSame) {
  const auto& m = test_model();
  const Target t = make_target(ctx(), m, 48, 3);
  ops::RasterOptions o;
  o.width = o.height = 48;
  render::FaceRenderer own(ctx(), m, 1, o);
  render::FaceRenderer shared(ctx(), m, model::share_device_model(own.device_model()), 1, o);
  own.render({t.gt});
  shared.render({t.gt});
  EXPECT_EQ(own.image(0).pixels, shared.image(0).pixels);
  EXPECT_EQ(own.shape(0), shared.shape(0));
  model::FaceModel other = m;
  other.albedo_basis.clear();
  EXPECT_THROW(render::FaceRenderer(ctx(), other, model::share_device_model(own.device_model()), 1, o), InputError);
}

TEST_F(FitTest, FitRecoversARenderedFace) {
  const auto& m = test_model();
  const int64_t size = 96;
  const Target t = make_target(ctx(), m, size, 5);
  fit::FaceFitter fitter(ctx(), m, {t.image}, {t.landmarks}, t.coverage);
  fit::FitOptions o;
  o.landmark_steps = 150;
  o.photo_steps = 200;
  const auto rep = fitter.fit(o);
  const io::Image fitted = fitter.renderer().image(0, {0.2f, 0.3f, 0.4f});
  const double psnr = masked_psnr(fitted, t.image, t.coverage);
  const double err_mm = 10.0 * aligned_error(fitter.renderer().shape(0), t.shape);  // test model units: cm
  RecordProperty("landmark_rmse_px", std::to_string(rep.landmark_rmse_px));
  RecordProperty("psnr_db", std::to_string(psnr));
  RecordProperty("vertex_error_mm", std::to_string(err_mm));
  EXPECT_LT(rep.landmark_rmse_px, 0.5);
  EXPECT_GT(psnr, 30.0);
  // 3D from one view: depth modes are weakly observed. The issue aims under 1 mm; assert the
  // fit removes most of the mean face's error and report the figure.
  const double mean_err_mm = 10.0 * aligned_error(m.mean, t.shape);
  RecordProperty("mean_face_error_mm", std::to_string(mean_err_mm));
  EXPECT_LT(err_mm, 0.5 * mean_err_mm) << "mean vertex error after similarity alignment";
  std::printf("fit: the mean face's error is %.3f mm\n", mean_err_mm);
  EXPECT_LT(rep.loss_history.back(), rep.loss_history.front());
  std::printf("fit: %d steps in %.2f s, landmark RMSE %.3f px, PSNR %.1f dB, vertex error %.3f mm\n", rep.steps,
              rep.seconds, rep.landmark_rmse_px, psnr, err_mm);
}

// Two photos of one person (same identity, other pose, expression and albedo): one beta is
// fitted for both (the default), so the rows stay identical and both shapes are recovered.
TEST_F(FitTest, FitOfTwoPhotosSharesTheIdentity) {
  const auto& m = test_model();
  const Target a = make_target(ctx(), m, 64, 21);
  const Target b = make_target(ctx(), m, 64, 22, &a.gt.beta, -0.3f);
  std::vector<float> mask = a.coverage;
  mask.insert(mask.end(), b.coverage.begin(), b.coverage.end());
  fit::FaceFitter fitter(ctx(), m, {a.image, b.image}, {a.landmarks, b.landmarks}, mask);
  fit::FitOptions o;
  o.landmark_steps = 120;
  o.photo_steps = 120;
  const auto rep = fitter.fit(o);
  ASSERT_EQ(rep.params.size(), 2u);
  EXPECT_EQ(rep.params[0].beta, rep.params[1].beta);
  EXPECT_LT(rep.landmark_rmse_px, 0.5);
  int i = 0;
  for (const Target* t : {&a, &b}) {
    const double err = aligned_error(fitter.renderer().shape(i++), t->shape),
                 mean_err = aligned_error(m.mean, t->shape);
    EXPECT_LT(err, 0.5 * mean_err) << "photo " << i;
  }
}

// Any subset of the AU-aware terms joins the recorded step by its weight; here L_G keeps the
// fitted AU blendshapes near the templates while eta is free, and L_au-corr joins in.
TEST_F(FitTest, FitStepCanIncludeTheAuTerms) {
  const auto& m = test_model();
  const Target t = make_target(ctx(), m, 64, 8);
  fit::FaceFitter fitter(ctx(), m, {t.image}, {t.landmarks}, t.coverage);
  fit::FitOptions o;
  o.landmark_steps = 60;
  o.photo_steps = 60;
  o.fit_eta = true;
  o.w_deformation = 1e-2f;
  o.w_au_corr = 1e-3f;
  const auto rep = fitter.fit(o);
  EXPECT_LT(rep.landmark_rmse_px, 1.0);
  for (double l : rep.loss_history) ASSERT_TRUE(std::isfinite(l));
  EXPECT_LT(rep.loss_history.back(), rep.loss_history.front());
}

// The quality bars on the real model: random identity within +-2 sigma, a few AUs,
// yaw within +-30 degrees, 224 x 224, fitted from the mean face.
// contour "silhouette": the jaw-contour landmarks are where a 2D detector puts them, on the
// outline (model/contour.h), not the model's fixed vertices.
Target ict_target(vk::Context& ctx, const model::FaceModel& m, std::vector<float> camera = {},
                  const std::string& contour = "fixed") {
  const int64_t size = 224;
  Target t;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1, 1);
  t.gt = render::default_params(m, size);
  for (size_t i = 0; i < t.gt.beta.size(); ++i) t.gt.beta[i] = (i < 20 ? 1.5f : 0.5f) * u(rng);
  t.gt.alpha[m.au_index(12)] = 0.8f;
  t.gt.alpha[m.au_index(1)] = 0.6f;
  t.gt.alpha[m.au_index(6)] = 0.4f;
  t.gt.pose[1] = float(25.0 * 3.14159265 / 180);
  t.gt.pose[0] = 0.08f;
  t.gt.camera = std::move(camera);
  ops::RasterOptions o;
  o.width = o.height = size;
  render::FaceRenderer r(ctx, m, 1, o);
  r.render({t.gt});
  t.image = r.image(0, {0.2f, 0.3f, 0.4f});
  if (contour == "silhouette")
    r.set_landmark_vertices(0, fit::detector_landmark_vertices(m, model::contour_lines(m), {t.gt}, r.center()));
  t.landmarks = r.landmarks_2d(0);
  t.coverage = r.coverage(0);
  t.shape = r.shape(0);
  return t;
}

TEST_F(FitTest, FitMeetsTheQualityBarsOnIct) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const Target t = ict_target(ctx(), m);
  fit::FaceFitter fitter(ctx(), m, {t.image}, {t.landmarks}, t.coverage);
  fit::FitOptions o;  // the defaults of `auface fit`, but for the landmarks' noise: these are exact
  o.landmark_sigma_px = 0.5f;
  const auto rep = fitter.fit(o);
  const io::Image fitted = fitter.renderer().image(0, {0.2f, 0.3f, 0.4f});
  const double psnr = masked_psnr(fitted, t.image, t.coverage);
  const double err_mm = 10.0 * aligned_error(fitter.renderer().shape(0), t.shape);
  RecordProperty("landmark_rmse_px", std::to_string(rep.landmark_rmse_px));
  RecordProperty("psnr_db", std::to_string(psnr));
  RecordProperty("vertex_error_mm", std::to_string(err_mm));
  std::printf(
      "ICT fit: %d steps in %.1f s, landmark RMSE %.3f px, PSNR %.1f dB, vertex error %.3f mm (mean face %.3f mm)\n",
      rep.steps, rep.seconds, rep.landmark_rmse_px, psnr, err_mm, 10.0 * aligned_error(m.mean, t.shape));
  EXPECT_LT(rep.landmark_rmse_px, 0.5);
  EXPECT_GT(psnr, 30.0);
  EXPECT_LT(err_mm, 0.75);  // measured 0.46 mm (gauss-newton + 120 steps; 0.53 with 200 + 250 adam steps)
}

// The same face with the landmarks a detector gives (Gaussian noise, 1.5 px per coordinate) and
// the defaults as they are: the landmark stage's identity prior keeps the shape as good as the
// slow first-order schedule kept it (1.28 mm both, measured), where a weak prior doubles it.
TEST_F(FitTest, FitOfNoisyLandmarksKeepsAPlausibleIdentity) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const Target t = ict_target(ctx(), m);
  std::vector<float> lm = t.landmarks;
  std::mt19937 rng(99);
  std::normal_distribution<float> noise(0.0f, 1.5f);
  for (auto& v : lm) v += noise(rng);
  fit::FaceFitter fitter(ctx(), m, {t.image}, {lm}, t.coverage);
  const auto rep = fitter.fit(fit::FitOptions{});
  const double err_mm = 10.0 * aligned_error(fitter.renderer().shape(0), t.shape);
  RecordProperty("vertex_error_mm", std::to_string(err_mm));
  std::printf("noisy-landmark ICT fit: vertex error %.3f mm, landmark RMSE %.2f px\n", err_mm, rep.landmark_rmse_px);
  EXPECT_LT(err_mm, 1.5);
  for (float b : rep.params[0].beta) ASSERT_LE(std::abs(b), 3.0f) << "beta_bound";
}

// A face seen from selfie distance (a pinhole of focal 450 px on the 224 crop: about 40 cm
// away, 28 deg across): fitted with the weak perspective of Eq. 11, the fit must bend the
// shape to explain the perspective; with the camera given, it need not.
TEST_F(FitTest, FitWithThePinholeCameraRecoversAPerspectiveFace) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const std::vector<float> cam = render::pinhole(450.0, 112.0, 112.0);
  const Target t = ict_target(ctx(), m, cam);
  // 0: weak perspective; 1: the true camera; 2: a pinhole starting at twice the focal length,
  // refined by the landmark stage under the log-normal prior.
  double err_mm[3] = {0, 0, 0}, rmse[3] = {0, 0, 0}, focal = 0;
  for (int run = 0; run < 3; ++run) {
    fit::FaceFitter fitter(ctx(), m, {t.image}, {t.landmarks}, t.coverage);
    if (run == 1) fitter.set_cameras({cam});
    if (run == 2) fitter.set_cameras({render::pinhole(900.0, 112.0, 112.0)});
    fit::FitOptions o;
    o.landmark_sigma_px = 0.5f;
    o.focal_log_sigma = run == 2 ? 1.0f : 0.0f;
    const auto rep = fitter.fit(o);
    if (run == 0) { EXPECT_TRUE(rep.params[0].camera.empty()); }
    if (run == 1) { EXPECT_EQ(rep.params[0].camera, cam); }
    if (run == 2) focal = 1.0 / rep.params[0].camera.at(0);
    err_mm[run] = 10.0 * aligned_error(fitter.renderer().shape(0), t.shape);
    rmse[run] = rep.landmark_rmse_px;
  }
  std::printf(
      "perspective ICT face (f = 450 px): weak-perspective fit %.3f mm, %.3f px; true pinhole %.3f mm, %.3f px; "
      "estimated from 900 px: f = %.0f px, %.3f mm, %.3f px\n",
      err_mm[0], rmse[0], err_mm[1], rmse[1], focal, err_mm[2], rmse[2]);
  RecordProperty("weak_vertex_error_mm", std::to_string(err_mm[0]));
  RecordProperty("pinhole_vertex_error_mm", std::to_string(err_mm[1]));
  RecordProperty("estimated_focal_px", std::to_string(focal));
  EXPECT_LT(rmse[1], 0.5);
  EXPECT_LT(err_mm[1], 0.75);             // measured 0.42 mm (0.46 on the weak-perspective render)
  EXPECT_LT(err_mm[1], 0.5 * err_mm[0]);  // measured 2.12 mm with the weak perspective
  EXPECT_NEAR(focal, 450.0, 60.0);        // measured 462 px
  EXPECT_LT(err_mm[2], 0.75);             // measured 0.42 mm
}

TEST(Contour, LinesRunFromEachContourLandmarkAcrossTheCheek) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const model::ContourLines c = model::contour_lines(m);
  ASSERT_EQ(c.lines.size(), 17u);
  size_t shortest = 99, longest = 0;
  for (int j = 0; j < 17; ++j)
    if (j != 8)
      shortest = std::min(shortest, c.lines[size_t(j)].size()), longest = std::max(longest, c.lines[size_t(j)].size());
  std::printf("ICT contour lines: %zu vertices, %zu-%zu per line\n", c.vertices().size(), shortest, longest);
  const auto at = [&](uint32_t v, int k) { return m.mean[size_t(3 * v + k)]; };
  for (int j = 0; j < 17; ++j) {
    const auto& line = c.lines[size_t(j)];
    ASSERT_EQ(line.at(0), m.landmarks[size_t(j)]) << j;
    if (j == 8) {
      EXPECT_EQ(line.size(), 1u);
      continue;
    }
    EXPECT_GE(line.size(), j == 7 || j == 9 ? 2u : 3u) << j;      // the chin's sides are short
    EXPECT_EQ(line.size(), c.lines[size_t(16 - j)].size()) << j;  // the mesh is symmetric
    const uint32_t l = line[0];
    for (size_t k = 1; k < line.size(); ++k) {
      const uint32_t v = line[k];
      EXPECT_GT(at(v, 0) * at(l, 0), 0) << j;                       // same side
      EXPECT_LT(std::abs(at(v, 0)), std::abs(at(line[k - 1], 0)));  // outside in
      EXPECT_GE(std::abs(at(v, 0)), 0.6f * std::abs(at(l, 0)));
      EXPECT_LE(std::abs(at(v, 1) - at(l, 1)), 0.3f) << j;  // cm: within 3 mm of the landmark's height
      EXPECT_GE(at(v, 2), at(l, 2));                        // in front of it
    }
  }
}

TEST(Contour, SilhouetteLandmarksSlideOnTheFarSideOfATurnedFace) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const model::ContourLines c = model::contour_lines(m);
  const ops::Center centre = ops::model_center(m.mean, m.landmarks);
  render::FaceParams q = render::default_params(m, 224);
  EXPECT_EQ(fit::detector_landmark_vertices(m, c, {q}, centre), m.landmarks);  // frontal: the model's own
  for (const float yaw : {-0.5f, 0.5f}) {
    q.pose[1] = yaw;
    const auto v = fit::detector_landmark_vertices(m, c, {q}, centre);
    // The side turned away (x < 0 in the image, 0 ... 7, for one sign of yaw; 9 ... 16 for the
    // other) slides, the other keeps its vertices; the inner 51 never change.
    int moved_low = 0, moved_high = 0;
    for (int j = 0; j < 8; ++j) moved_low += v[size_t(j)] != m.landmarks[size_t(j)];
    for (int j = 9; j < 17; ++j) moved_high += v[size_t(j)] != m.landmarks[size_t(j)];
    EXPECT_GE(std::max(moved_low, moved_high), 4) << yaw;
    EXPECT_LE(std::min(moved_low, moved_high), 1) << yaw;
    for (int j = 17; j < 68; ++j) EXPECT_EQ(v[size_t(j)], m.landmarks[size_t(j)]);
  }
}

TEST_F(FitTest, FitWithSilhouetteContoursMatchesADetectorsOutline) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  // The target's contour landmarks lie on the outline of its turned face (25 deg yaw), as a
  // detector marks them; fixed contour vertices then pull the jaw onto the outline.
  const Target t = ict_target(ctx(), m, {}, "silhouette");
  double err_mm[2] = {0, 0}, rmse[2] = {0, 0};
  const fit::LandmarkEmbedding embedding[2] = {fit::LandmarkEmbedding::Model, fit::LandmarkEmbedding::Detector};
  for (int run = 0; run < 2; ++run) {
    fit::FaceFitter fitter(ctx(), m, {t.image}, {t.landmarks}, t.coverage);
    fit::FitOptions o;
    o.landmark_sigma_px = 0.5f;
    o.landmark_embedding = embedding[run];
    const auto rep = fitter.fit(o);
    err_mm[run] = 10.0 * aligned_error(fitter.renderer().shape(0), t.shape);
    rmse[run] = rep.landmark_rmse_px;
  }
  std::printf("outline landmarks of a turned ICT face: model embedding %.3f mm, %.3f px; detector %.3f mm, %.3f px\n",
              err_mm[0], rmse[0], err_mm[1], rmse[1]);
  RecordProperty("fixed_vertex_error_mm", std::to_string(err_mm[0]));
  RecordProperty("silhouette_vertex_error_mm", std::to_string(err_mm[1]));
  EXPECT_LT(rmse[1], 0.5);
  EXPECT_LT(err_mm[1], 0.75);
  EXPECT_LT(err_mm[1], 0.8 * err_mm[0]);
}

}  // namespace
}  // namespace auface::test
