// The landmark stage's CPU solver (trainer/fit/landmark_solver.h): its energy is the objective's,
// it reaches a stationary point, and it freezes, separates and refuses as documented.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "fit/fitter.h"
#include "fit/landmark_solver.h"
#include "model/contour.h"
#include "model_fixtures.h"
#include "objective/objective.h"
#include "objective_rig.h"
#include "op_check.h"
#include "ops/assemble.h"
#include "ops/losses.h"
#include "vk_test.h"

namespace auface::test {
namespace {

using objective::Term;

class LandmarkSolverTest : public VkTest {};

// The landmark stage's CPU solver (trainer/fit/landmark_solver.h) minimises the objective's own
// terms: its energy equals what the GPU objective reports for the same coefficients.
fit::LandmarkProblem landmark_problem(Rig& s, float w_lmk) {
  fit::LandmarkProblem p;
  p.targets = s.obj.landmarks().download<float>();
  p.landmark_weights = ops::landmark_weights("deep3d");
  p.center = s.obj.renderer().center();
  p.w_landmark = w_lmk, p.w_beta = 1e-3, p.w_alpha = 1e-3;
  p.alpha_lower = 0, p.alpha_upper = 1e30;
  return p;
}

TEST_F(LandmarkSolverTest, LandmarkSolverEnergyIsTheObjectives) {
  const auto& m = test_model();
  Rig s(ctx(), m);
  objective::LossWeights w;
  w[Term::Landmark] = 3e-2f;
  w[Term::SparseBeta] = w[Term::SparseAlpha] = 1e-3f;
  s.obj.set_options({"deep3d"});
  s.run(ctx(), w);
  const auto v = s.obj.values();
  const auto e = fit::landmark_energy(m, landmark_problem(s, 3e-2f), random_faces(m, 2, 40, 9));
  EXPECT_NEAR(e.landmark, v[size_t(Term::Landmark)], 1e-5 * v[size_t(Term::Landmark)]);
  EXPECT_NEAR(e.sp_beta, v[size_t(Term::SparseBeta)], 1e-5 * v[size_t(Term::SparseBeta)]);
  EXPECT_NEAR(e.sp_alpha, v[size_t(Term::SparseAlpha)], 1e-5 * v[size_t(Term::SparseAlpha)]);
  // Each image with its own landmark vertices (contour landmarks on the lines of
  // model/contour.h): image 0 the innermost vertex of every line, image 1 the second.
  const model::ContourLines c = model::contour_lines(m);
  fit::LandmarkProblem p = landmark_problem(s, 3e-2f);
  int moved = 0;
  for (int64_t b = 0; b < 2; ++b) {
    std::vector<uint32_t> lv = m.landmarks;
    for (int j = 0; j < model::kContourLandmarks; ++j) {
      const auto& line = c.lines[size_t(j)];
      lv[size_t(j)] = b == 0 ? line.back() : line[std::min<size_t>(1, line.size() - 1)];
      moved += lv[size_t(j)] != m.landmarks[size_t(j)];
    }
    s.obj.set_landmark_vertices(b, lv);
    EXPECT_EQ(s.obj.renderer().landmark_vertices(b), lv);
    p.vertices.insert(p.vertices.end(), lv.begin(), lv.end());
  }
  EXPECT_GT(moved, 8);  // the test model's lines are not empty
  s.run(ctx(), w);
  const auto v2 = s.obj.values();
  const auto e2 = fit::landmark_energy(m, p, random_faces(m, 2, 40, 9));
  EXPECT_NE(v2[size_t(Term::Landmark)], v[size_t(Term::Landmark)]);
  EXPECT_NEAR(e2.landmark, v2[size_t(Term::Landmark)], 1e-5 * v2[size_t(Term::Landmark)]);
  // The full render chain (with the image term) reads the same vertices.
  w[Term::Image] = 1.0f;
  s.run(ctx(), w);
  EXPECT_NEAR(s.obj.values()[size_t(Term::Landmark)], v2[size_t(Term::Landmark)], 1e-5 * v2[size_t(Term::Landmark)]);
  // A vertex that is no landmark candidate is refused, naming it.
  const auto candidates = c.vertices();
  uint32_t stray = 0;
  while (std::binary_search(candidates.begin(), candidates.end(), stray) ||
         std::find(m.landmarks.begin(), m.landmarks.end(), stray) != m.landmarks.end())
    ++stray;
  std::vector<uint32_t> bad = m.landmarks;
  bad[3] = stray;
  EXPECT_THROW(s.obj.set_landmark_vertices(0, bad), InputError);
}

// From the mean face, Levenberg-Marquardt reaches a stationary point of the landmark stage:
// every free unknown's derivative (central differences of the energy) is near zero, the
// energy falls at every accepted step, alpha stays in its bounds and the shared beta is one.
TEST_F(LandmarkSolverTest, LandmarkSolverReachesAStationaryPoint) {
  const auto& m = test_model();
  Rig s(ctx(), m);
  const fit::LandmarkProblem p = landmark_problem(s, 3e-2f);
  std::vector<render::FaceParams> x;
  for (int b = 0; b < 2; ++b) x.push_back(random_faces(m, 1, 40, 30)[0]);
  for (auto& q : x) std::fill(q.beta.begin(), q.beta.end(), 0.0f), std::fill(q.alpha.begin(), q.alpha.end(), 0.0f);
  const auto total = [&](const std::vector<render::FaceParams>& y) {
    const auto e = fit::landmark_energy(m, p, y);
    return e.landmark + e.sp_beta + e.sp_alpha;
  };
  // Numeric derivatives along each unknown (a shared beta moves in both photos at once).
  const auto gradient = [&](const std::vector<render::FaceParams>& y, bool skip_bound) {
    std::vector<double> g;
    const auto d = [&](auto&& set) {
      auto a = y, b = y;
      set(a, 1e-3f), set(b, -1e-3f);
      g.push_back((total(a) - total(b)) / 2e-3);
    };
    for (size_t i = 0; i < 6; ++i)
      for (size_t k = 0; k < 2; ++k) d([&](auto& z, float h) { z[k].pose[i] += h; });
    for (size_t n = 0; n < y[0].beta.size(); ++n) d([&](auto& z, float h) { z[0].beta[n] += h, z[1].beta[n] += h; });
    for (size_t k = 0; k < 2; ++k)
      for (size_t j = 0; j < y[k].alpha.size(); ++j)
        if (!skip_bound || y[k].alpha[j] > 0) d([&](auto& z, float h) { z[k].alpha[j] += h; });
    return g;
  };
  const auto norm = [](const std::vector<double>& g) {
    double s2 = 0;
    for (double v : g) s2 += v * v;
    return std::sqrt(s2);
  };
  const double g0 = norm(gradient(x, false)), e0 = total(x);
  const auto rep = fit::solve_landmarks(m, p, x);
  ASSERT_GE(rep.energy.size(), 3u);
  EXPECT_DOUBLE_EQ(rep.energy.front(), e0);
  for (size_t i = 1; i < rep.energy.size(); ++i) EXPECT_LT(rep.energy[i], rep.energy[i - 1]) << "step " << i;
  EXPECT_NEAR(rep.energy.back(), total(x), 1e-9 * e0);
  EXPECT_LT(rep.energy.back(), 0.05 * e0);
  EXPECT_LE(rep.iterations, 30);
  EXPECT_EQ(x[0].beta, x[1].beta);
  for (const auto& q : x)
    for (float a : q.alpha) EXPECT_GE(a, 0.0f);
  EXPECT_LT(norm(gradient(x, true)), 1e-3 * g0) << "not stationary (start |g| " << g0 << ")";
  // An alpha held at its bound has a derivative pointing outside (>= 0), as the active set says.
  for (size_t k = 0; k < 2; ++k)
    for (size_t j = 0; j < x[k].alpha.size(); ++j)
      if (x[k].alpha[j] == 0) {
        auto up = x;
        up[k].alpha[j] += 1e-3f;
        EXPECT_GE(total(up) - total(x), -1e-9 * e0) << "alpha " << j << " of photo " << k;
      }
}

// Frozen groups stay, separate identities are separate problems, and the fit refuses the
// solver for terms it does not take (auto falls back to adam).
TEST_F(LandmarkSolverTest, LandmarkSolverFreezesSeparatesAndRefuses) {
  const auto& m = test_model();
  Rig s(ctx(), m);
  fit::LandmarkProblem p = landmark_problem(s, 3e-2f);
  const auto start = random_faces(m, 2, 40, 31);
  p.train_beta = false;
  auto x = start;
  fit::solve_landmarks(m, p, x);
  EXPECT_EQ(x[0].beta, start[0].beta);
  EXPECT_EQ(x[1].beta, start[1].beta);
  EXPECT_NE(x[0].pose, start[0].pose);
  p.train_beta = true;
  p.share_identity = false;
  x = start;
  fit::solve_landmarks(m, p, x);
  EXPECT_NE(x[0].beta, x[1].beta);
  // Photo 1 solved alone (its own problem, the same weights) lands where it landed in the pair.
  fit::LandmarkProblem p1 = p;
  p1.targets.erase(p1.targets.begin(), p1.targets.begin() + 2 * model::kLandmarks);
  p1.w_landmark = p.w_landmark / 2, p1.w_beta = p.w_beta / 2, p1.w_alpha = p.w_alpha / 2;  // the 1 / B of each term
  std::vector<render::FaceParams> y = {start[1]};
  fit::solve_landmarks(m, p1, y);
  EXPECT_EQ(y[0].beta, x[1].beta);
  EXPECT_EQ(y[0].pose, x[1].pose);

  // A start outside the bounds is projected and solved from there.
  p.share_identity = true, p.beta_lower = -1, p.beta_upper = 1;
  x = start;
  x[0].beta[0] = x[1].beta[0] = 5.0f;
  x[0].alpha[0] = -2.0f;
  const auto rep = fit::solve_landmarks(m, p, x);
  EXPECT_GT(rep.energy.size(), 1u);
  for (const auto& q : x) {
    for (float b : q.beta) EXPECT_LE(std::abs(b), 1.0f);
    for (float a : q.alpha) EXPECT_GE(a, 0.0f);
  }

  fit::FitOptions o;
  EXPECT_EQ(fit::fit_stages(o)[0].solver, "gauss-newton");
  // The landmark stage's identity prior is the MAP weight of its noise; the image stage keeps w_beta.
  EXPECT_FLOAT_EQ(fit::fit_stages(o)[0].weights[Term::SparseBeta], 1.5f * 1.5f * 3e-2f / 68);
  EXPECT_FLOAT_EQ(fit::fit_stages(o)[1].weights[Term::SparseBeta], 1e-4f);
  o.landmark_sigma_px = 0;
  EXPECT_FLOAT_EQ(fit::fit_stages(o)[0].weights[Term::SparseBeta], 1e-4f);
  o.landmark_sigma_px = -1;
  EXPECT_THROW(fit::fit_stages(o), InputError);
  o.landmark_sigma_px = 1.5f;
  // The AU prior: with its width s (default 0.25) the same MAP weight over s^2 in both stages,
  // w_alpha the floor; s = 0: w_alpha alone.
  for (const auto& stage : fit::fit_stages(o))
    EXPECT_FLOAT_EQ(stage.weights[Term::SparseAlpha], 1.5f * 1.5f * 3e-2f / 68 / (0.25f * 0.25f));
  o.alpha_prior_sigma = 100;
  EXPECT_FLOAT_EQ(fit::fit_stages(o)[1].weights[Term::SparseAlpha], 1e-4f);
  o.alpha_prior_sigma = 0;
  EXPECT_FLOAT_EQ(fit::fit_stages(o)[0].weights[Term::SparseAlpha], 1e-4f);
  o.alpha_prior_sigma = -1;
  EXPECT_THROW(fit::fit_stages(o), InputError);
  o.alpha_prior_sigma = 0.25f;
  o.w_au_corr = 1e-3f;
  EXPECT_EQ(fit::fit_stages(o)[0].solver, "adam");
  o.landmark_solver = fit::LandmarkSolver::GaussNewton;
  EXPECT_THROW(fit::fit_stages(o), InputError);
  o.w_au_corr = 0, o.fit_eta = true;
  EXPECT_THROW(fit::fit_stages(o), InputError);
  o.fit_eta = false, o.landmark_solver = fit::LandmarkSolver::Adam;
  EXPECT_EQ(fit::fit_stages(o)[0].solver, "adam");
}

}  // namespace
}  // namespace auface::test
