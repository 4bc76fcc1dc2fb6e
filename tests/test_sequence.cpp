// Sequences (trainer/fit/sequence.h): frames of one subject fitted with one shared identity,
// jointly and window by window, against per-frame fits.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "error.h"
#include "fit/fitter.h"
#include "fit/sequence.h"
#include "model_fixtures.h"
#include "shape_metrics.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=SequenceTest.*): VkTest fails any validation message.
class SequenceTest : public VkTest {};

// Four frames of one subject (one identity; different AUs, poses and light): fitted as a
// sequence with one shared beta, the meshes are closer to the truth than fitted one by one.
TEST_F(SequenceTest, SequenceFitWithSharedIdentityBeatsPerFrameFits) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> beta(size_t(m.identity_modes()));
  for (size_t i = 0; i < beta.size(); ++i) beta[i] = (i < 20 ? 1.5f : 0.4f) * u(rng);
  std::vector<io::Image> frames;
  std::vector<std::vector<float>> lms, shapes;
  std::vector<float> masks;
  ops::RasterOptions ro;
  ro.width = ro.height = 224;
  render::FaceRenderer r(ctx(), m, 1, ro);
  const int aus[4][2] = {{12, 6}, {1, 2}, {4, 7}, {15, 17}};
  for (int f = 0; f < 4; ++f) {
    render::FaceParams p = render::default_params(m, 224);
    p.beta = beta;
    for (int k : aus[f]) p.alpha[size_t(m.au_index(k))] = 0.5f + 0.3f * u(rng);
    p.pose[1] = 0.45f * u(rng);
    p.pose[0] = 0.1f * u(rng);
    r.render({p});
    frames.push_back(r.image(0, {0.3f, 0.3f, 0.35f}));
    lms.push_back(r.landmarks_2d(0));
    shapes.push_back(r.shape(0));
    const auto cov = r.coverage(0);
    masks.insert(masks.end(), cov.begin(), cov.end());
  }
  double mm[2];
  for (int shared = 0; shared < 2; ++shared) {
    fit::FaceFitter fitter(ctx(), m, frames, lms, masks);
    fit::FitOptions o;
    o.share_identity = shared == 1;
    fitter.fit(o);
    double e = 0;
    for (int f = 0; f < 4; ++f) e += 10.0 * aligned_error(fitter.renderer().shape(f), shapes[size_t(f)]) / 4;
    mm[shared] = e;
  }
  std::printf("4-frame sequence: mean vertex error %.3f mm per frame alone, %.3f mm with the shared identity\n", mm[0],
              mm[1]);
  EXPECT_LT(mm[1], mm[0]);
}

// A 12-frame clip of one subject (the head turning, a smile coming and going) fitted through
// train::fit_sequence in windows of 3 frames with the identity from 4 keyframes: every frame
// comes back once, in order; no window holds more than 3; every frame has the one identity;
// and the meshes, from warm-started windows with a third of the photometric steps, are about
// as close to the truth as one joint fit of all 12 frames, and closer than fits frame by frame.
TEST_F(SequenceTest, WindowedSequenceFitKeepsTheJointFitsAccuracy) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> beta(size_t(m.identity_modes()));
  for (size_t i = 0; i < beta.size(); ++i) beta[i] = (i < 20 ? 1.5f : 0.4f) * u(rng);
  const int64_t S = 128, n = 12;
  ops::RasterOptions ro;
  ro.width = ro.height = S;
  render::FaceRenderer r(ctx(), m, 1, ro);
  fit::WindowInputs clip;
  std::vector<std::vector<float>> shapes;
  for (int64_t f = 0; f < n; ++f) {
    const double t = 2 * 3.14159265358979 * double(f) / double(n);
    render::FaceParams p = render::default_params(m, S);
    p.beta = beta;
    p.alpha[size_t(m.au_index(12))] = float(0.8 * std::max(0.0, std::sin(t)));
    p.alpha[size_t(m.au_index(6))] = float(0.5 * std::max(0.0, std::sin(t)));
    p.alpha[size_t(m.au_index(1))] = float(0.6 * std::max(0.0, -std::sin(t)));
    p.pose[1] = float(0.4 * std::sin(t + 1));
    p.pose[0] = float(0.08 * std::cos(t));
    r.render({p});
    clip.frames.push_back(size_t(f));
    clip.crops.push_back(r.image(0, {0.3f, 0.3f, 0.35f}));
    clip.landmarks.push_back(r.landmarks_2d(0));
    shapes.push_back(r.shape(0));
    const auto cov = r.coverage(0);
    clip.masks.insert(clip.masks.end(), cov.begin(), cov.end());
  }
  struct Run {
    double mm = 0, seconds = 0;
  };
  const auto run = [&](int64_t window, bool shared, int warm_steps) {
    fit::FitOptions o;
    o.share_identity = shared;
    o.landmark_sigma_px = 0.5f;  // exact landmarks
    fit::SequenceOptions so;
    so.window = window;
    so.identity_frames = 4;
    so.window_photo_steps = warm_steps;
    std::vector<size_t> seen;
    std::vector<std::vector<float>> betas;
    Run out;
    const auto load = [&](const std::vector<size_t>& frames) { return fit::select_frames(clip, frames); };
    const auto done = [&](const fit::WindowInputs& w, const fit::FitReport& rep, fit::FaceFitter& fitter) {
      EXPECT_LE(int64_t(w.frames.size()), window);
      for (size_t k = 0; k < w.frames.size(); ++k) {
        seen.push_back(w.frames[k]);
        betas.push_back(rep.params[k].beta);
        out.mm += 10.0 * aligned_error(fitter.renderer().shape(int64_t(k)), shapes[w.frames[k]]) / double(n);
      }
    };
    const fit::SequenceReport rep =
        fit::fit_sequence(ctx(), m, fit::consecutive_windows(size_t(n), window), o, so, load, done);
    out.seconds = rep.seconds;
    std::vector<size_t> order;
    for (size_t f = 0; f < size_t(n); ++f) order.push_back(f);
    EXPECT_EQ(seen, order);
    if (shared) {
      for (const auto& b : betas) EXPECT_EQ(b, betas[0]);
    }
    EXPECT_EQ(rep.identity_frames.size(), window < n && shared ? 4u : 0u);
    return out;
  };
  const Run alone = run(n, false, -1), joint = run(n, true, -1), windowed = run(3, true, -1);
  std::printf(
      "12-frame clip: vertex error %.3f mm frame by frame (%.1f s), %.3f joint (%.1f s), %.3f in windows of 3 with a "
      "third of the photometric steps (%.1f s)\n",
      alone.mm, alone.seconds, joint.mm, joint.seconds, windowed.mm, windowed.seconds);
  EXPECT_LT(windowed.mm, alone.mm);
  EXPECT_LT(windowed.mm, 1.15 * joint.mm);
}

// The state a resumed sequence fit goes on from survives its JSON form exactly (every float,
// the windows' reports), and a malformed one is refused by name.
TEST_F(SequenceTest, StateRoundTripsExactlyThroughJson) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1e3f, 1e3f);
  const auto values = [&](size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = u(rng) * std::pow(10.0f, float(int(rng() % 9) - 4));
    return v;
  };
  const auto params = [&] {
    render::FaceParams p;
    p.pose = values(6), p.beta = values(7), p.alpha = values(5), p.eta = values(10), p.delta = values(3);
    p.gamma = values(27), p.camera = values(3);
    return p;
  };
  fit::SequenceState s;
  s.report.identity_frames = {1, 5, 9};
  s.report.identity.params = {params(), params()};
  s.report.identity.loss_history = {0.5, 0.25, 1.0 / 3.0};
  s.report.identity.stages = {{"landmarks", "gauss-newton", 4, 0.125}};
  s.report.identity.final_terms[2] = 1e-7;
  s.report.subject = params();
  s.previous = params();
  s.have_previous = true;
  s.windows_passed = 4;
  s.frames_passed = 13;
  fit::SequenceReport::Window w{{4, 5, 6}, {}};
  w.fit.steps = 42;
  w.fit.landmark_rmse_px = 0.1 + 1e-12;
  const nlohmann::json text = nlohmann::json::parse(fit::state_to_json(s).dump());
  const fit::SequenceState back = fit::state_from_json(text);
  const auto same = [](const render::FaceParams& a, const render::FaceParams& b) {
    return a.pose == b.pose && a.beta == b.beta && a.alpha == b.alpha && a.eta == b.eta && a.delta == b.delta &&
           a.gamma == b.gamma && a.camera == b.camera;
  };
  EXPECT_TRUE(same(back.report.subject, s.report.subject));
  EXPECT_TRUE(same(back.previous, s.previous));
  ASSERT_EQ(back.report.identity.params.size(), 2u);
  EXPECT_TRUE(same(back.report.identity.params[1], s.report.identity.params[1]));
  EXPECT_EQ(back.report.identity.loss_history, s.report.identity.loss_history);
  EXPECT_EQ(back.report.identity.final_terms, s.report.identity.final_terms);
  EXPECT_EQ(back.report.identity.stages[0].solver, "gauss-newton");
  EXPECT_EQ(back.report.identity_frames, s.report.identity_frames);
  EXPECT_EQ(back.windows_passed, 4u);
  EXPECT_EQ(back.frames_passed, 13u);
  EXPECT_TRUE(back.have_previous);
  const auto wb = fit::window_from_json(nlohmann::json::parse(fit::window_to_json(w).dump()));
  EXPECT_EQ(wb.frames, w.frames);
  EXPECT_EQ(wb.fit.steps, 42);
  EXPECT_EQ(wb.fit.landmark_rmse_px, w.fit.landmark_rmse_px);
  nlohmann::json broken = text;
  broken.erase("previous");
  try {
    fit::state_from_json(broken);
    ADD_FAILURE() << "a state without 'previous' was read";
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("previous"), std::string::npos) << e.what(); }
  broken = text;
  broken["windows_passed"] = "four";
  EXPECT_THROW(fit::state_from_json(broken), InputError);
}

}  // namespace
}  // namespace auface::test
