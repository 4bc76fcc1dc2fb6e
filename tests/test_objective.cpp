// The shared objective (trainer/objective/objective.h): terms add up, the landmark chain matches
// the double reference, repeated recordings are bit-identical, a landmark fit recorded once and
// resubmitted recovers a face. AdamW's rules: test_optim.cpp; the landmark solver:
// test_landmark_solver.cpp.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

#include "fit/fitter.h"
#include "fit/landmark_solver.h"
#include "model/contour.h"
#include "model_fixtures.h"
#include "nn/optim.h"
#include "objective/objective.h"
#include "objective_rig.h"
#include "ops/assemble.h"
#include "ops/losses.h"
#include "ops/project.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=ObjectiveTest.*): VkTest fails any validation message.
class ObjectiveTest : public VkTest {};

using objective::Term;
using render::Group;

// Each term recorded alone gives the value it has in the full objective, and the full
// objective's gradient is the sum of the terms' gradients. The image term brings the landmark
// term's full-mesh path; alone, the landmark term takes the 68-row chain: the same gradient.
void check_terms_add_up(vk::Context& ctx, bool pinhole) {
  Rig s(ctx, test_model(), pinhole);
  ASSERT_EQ(s.obj.renderer().perspective(), pinhole);
  const objective::LossWeights w = all_terms();
  const auto g_all = s.run(ctx, w);
  const auto v_all = s.obj.values();
  EXPECT_EQ(0, std::memcmp(g_all.data(), s.run(ctx, w).data(), g_all.size() * 4)) << "bit-identical repeat";
  std::vector<double> sum(g_all.size(), 0.0);
  for (int t = 0; t < objective::kTerms; ++t) {
    objective::LossWeights one;
    one[Term(t)] = w[Term(t)];
    const auto g = s.run(ctx, one);
    const auto v = s.obj.values();
    EXPECT_GT(v[size_t(t)], 0.0) << objective::term_name(Term(t));
    EXPECT_NEAR(v[size_t(t)], v_all[size_t(t)], 1e-5 * std::abs(v_all[size_t(t)])) << objective::term_name(Term(t));
    for (int u = 0; u < objective::kTerms; ++u) {
      if (u != t) { EXPECT_EQ(v[size_t(u)], 0.0) << "term " << objective::term_name(Term(u)) << " was not recorded"; }
    }
    for (size_t i = 0; i < g.size(); ++i) sum[i] += g[i];
  }
  // Per group, relative to the group's largest gradient (the float sums run in another order).
  const auto& l = s.obj.layout();
  for (int gi = 0; gi < render::kGroups; ++gi) {
    const int64_t o = l.offset[size_t(gi)], n = l.B * l.width[size_t(gi)];
    expect_close(std::vector<float>(g_all.begin() + o, g_all.begin() + o + n),
                 std::vector<double>(sum.begin() + o, sum.begin() + o + n), 1e-4, render::group_name(Group(gi)));
  }
  EXPECT_NEAR(objective::Objective::total(v_all), std::accumulate(v_all.begin(), v_all.end(), 0.0), 1e-12);
}

TEST_F(ObjectiveTest, ObjectiveGradientIsTheSumOfItsTerms) { check_terms_add_up(ctx(), false); }
// With pinhole cameras: the 68-row chain and the full chain (normals in the weak frame) agree.
TEST_F(ObjectiveTest, ObjectiveGradientIsTheSumOfItsTermsWithPinholeCameras) { check_terms_add_up(ctx(), true); }

// The landmark term alone (68-row chain) against the double reference of the whole chain:
// assemble, project, the weighted landmark loss and both backward passes.
void check_landmark_chain(vk::Context& ctx, bool pinhole) {
  const auto& m = test_model();
  Rig s(ctx, m, pinhole);
  objective::LossWeights w;
  w[Term::Landmark] = 0.5f;
  const auto g = s.run(ctx, w);
  const auto& l = s.obj.layout();
  const int64_t B = l.B, V = m.vertices;
  auto group = [&](const Tensor& t) {
    const auto f = t.download<float>();
    return std::vector<double>(f.begin(), f.end());
  };
  const auto& r = s.obj.renderer();
  const auto beta = group(r.beta), eta = group(r.eta), alpha = group(r.alpha), pose = group(r.pose),
             cam = group(r.camera);
  const auto S = ops::ref::assemble_forward(m, B, beta, eta, alpha);
  const auto X = ops::ref::project_forward(B, V, pose, S, r.center(), cam);
  const auto tf = s.obj.landmarks().download<float>();
  const std::vector<double> target(tf.begin(), tf.end());
  const auto wf = ops::landmark_weights("deep3d");
  const std::vector<double> lw(wf.begin(), wf.end());
  std::vector<double> gX(size_t(B * V * 3), 0.0);
  const double loss = ops::ref::landmark_loss(B, V, X, m.landmarks, target, lw, 0.5, gX);
  EXPECT_NEAR(s.obj.values()[size_t(Term::Landmark)], loss, 1e-4 * loss);
  std::vector<double> gS, gpose, gbeta, geta, galpha;
  ops::ref::project_backward(B, V, pose, S, gX, gS, gpose, r.center(), cam);
  ops::ref::assemble_backward(m, B, eta, alpha, gS, gbeta, geta, galpha);
  auto part = [&](Group gr) {
    const int64_t o = l.offset_of(gr);
    return std::vector<float>(g.begin() + o, g.begin() + o + l.B * l.width_of(gr));
  };
  expect_close(part(Group::Pose), gpose, 1e-4, "pose");
  expect_close(part(Group::Beta), gbeta, 1e-4, "beta");
  expect_close(part(Group::Eta), geta, 1e-4, "eta");
  expect_close(part(Group::Alpha), galpha, 1e-4, "alpha");
  for (Group gr : {Group::Delta, Group::Gamma})
    for (float x : part(gr)) ASSERT_EQ(x, 0.0f) << "no landmark gradient reaches " << render::group_name(gr);
}

TEST_F(ObjectiveTest, ObjectiveLandmarkChainMatchesTheReference) { check_landmark_chain(ctx(), false); }
TEST_F(ObjectiveTest, ObjectiveLandmarkChainMatchesTheReferenceWithPinholeCameras) {
  check_landmark_chain(ctx(), true);
}

TEST_F(ObjectiveTest, ObjectiveRejectsBadWeightsAndGroups) {
  Rig s(ctx(), test_model());
  vk::Recorder rec(ctx());
  rec.begin();
  objective::LossWeights w;
  w[Term::Landmark] = -1.0f;
  EXPECT_THROW(s.obj.record(rec, s.obj.renderer().coefficients(), s.g, w), InputError);
  w[Term::Landmark] = NAN;
  EXPECT_THROW(s.obj.record(rec, s.obj.renderer().coefficients(), s.g, w), InputError);
  w[Term::Landmark] = 1.0f;
  w[Term::Identity] = 1.0f;
  objective::ObjectiveOptions o;
  o.identity_group = 3;  // does not divide the batch of 2
  s.obj.set_options(o);
  EXPECT_THROW(s.obj.record(rec, s.obj.renderer().coefficients(), s.g, w), InputError);
  rec.end();
  EXPECT_EQ(objective::term_from_name("au_corr"), Term::AuCorr);
  EXPECT_THROW(objective::term_from_name("lmks"), InputError);
}

// Landmarks of faces with known identity, AUs and pose; pose, beta and alpha fitted from the
// mean face: the objective's landmark chain and AdamW over the coefficient buffer, recorded
// once and resubmitted every step (the learning rate is the only thing the host changes).
TEST_F(ObjectiveTest, LandmarkFitRecoversTheProjectedLandmarks) {
  const auto& fm = test_model();
  const int64_t B = 2, V = fm.vertices;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> beta_gt, alpha_gt, eta, pose_gt;
  for (int64_t i = 0; i < B * fm.identity_modes(); ++i) beta_gt.push_back(float(1.5 * u(rng)));
  for (int64_t i = 0; i < B * fm.au_count(); ++i) alpha_gt.push_back(float(0.5 + 0.5 * u(rng)));
  for (int64_t b = 0; b < B; ++b) eta.insert(eta.end(), fm.au_template_weights.begin(), fm.au_template_weights.end());
  for (int64_t b = 0; b < B; ++b)
    for (double x : {0.15 * u(rng), 0.4 * u(rng), 0.1 * u(rng), 9.0 + u(rng), 112 + 5 * u(rng), 112 + 5 * u(rng)})
      pose_gt.push_back(float(x));
  const auto S_gt = ops::ref::assemble_forward(fm, B, beta_gt, eta, alpha_gt);
  const auto X_gt = ops::ref::project_forward(B, V, pose_gt, S_gt, ops::model_center(fm.mean, fm.landmarks));
  std::vector<float> target;
  for (int64_t b = 0; b < B; ++b)
    for (uint32_t l : fm.landmarks)
      for (int c = 0; c < 2; ++c) target.push_back(float(X_gt[(b * V + l) * 3 + c]));

  objective::ObjectiveOptions oo;
  oo.landmark_weights = "uniform";
  objective::Objective obj(ctx(), fm, B, ops::RasterOptions{});
  obj.set_options(oo);
  obj.landmarks().upload(target);
  auto& r = obj.renderer();
  for (int64_t b = 0; b < B; ++b) {
    render::FaceParams p = render::default_params(fm, 224);
    p.pose = {0, 0, 0, 8, 112, 112};
    r.set_params(b, p);
  }
  const auto& l = obj.layout();
  Tensor grad = Tensor::empty(ctx(), {l.size}, DType::f32, "grad");
  grad.fill(0.0f);
  const auto g = render::Coefficients::views(grad, l);
  // Base rate 0.01; beta x5, alpha x2, pose (radians, pixels per cm, pixels) x2, x10, x100.
  std::vector<nn::ElementRule> rules(size_t(l.size), nn::ElementRule{0.0f});
  const float pose_scale[6] = {2, 2, 2, 10, 100, 100};
  for (int64_t i = 0; i < B * 6; ++i) rules[size_t(l.offset_of(Group::Pose) + i)].lr_scale = pose_scale[i % 6];
  for (int64_t i = 0; i < B * l.N; ++i) rules[size_t(l.offset_of(Group::Beta) + i)].lr_scale = 5;
  for (int64_t i = 0; i < B * l.K; ++i) rules[size_t(l.offset_of(Group::Alpha) + i)].lr_scale = 2;
  nn::AdamW opt(ctx(), l.size, 0, nn::AdamWOptions{0.01f, 0.9f, 0.999f, 1e-8f, 0.0f, 0.0f});
  opt.set_rules(rules);
  objective::LossWeights w;
  w[Term::Landmark] = 1.0f;
  w[Term::SparseBeta] = 1e-3f;
  vk::Recorder rec(ctx());
  rec.begin();
  obj.record(rec, r.coefficients(), g, w);
  opt.record(rec, r.coefficient_buffer(), grad);
  rec.end();
  const int steps = 300;
  const auto eta0 = r.eta.download<float>();
  for (int t = 0; t < steps; ++t) {
    opt.set_lr(0.01f * (0.02f + 0.98f * 0.5f * (1.0f + std::cos(3.14159265f * float(t) / steps))));  // cosine
    rec.run();
  }
  EXPECT_EQ(opt.status().step, uint32_t(steps));
  EXPECT_EQ(r.eta.download<float>(), eta0) << "a frozen group (lr scale 0) does not move";
  double se = 0;
  rec.begin();
  r.record(rec);
  rec.end();
  rec.run();
  for (int64_t b = 0; b < B; ++b) {
    const auto lm = r.landmarks_2d(b);
    for (size_t i = 0; i < lm.size(); ++i) se += std::pow(lm[i] - target[size_t(b) * lm.size() + i], 2);
  }
  const double rmse = std::sqrt(se / double(B * 68));
  RecordProperty("landmark_rmse_px", std::to_string(rmse));
  EXPECT_LT(rmse, 0.5) << "landmark RMSE in pixels after " << steps << " steps";
}

// AdamW with rules: element i steps with lr * scale_i (0: neither it nor its moments change)
// and is clamped to [lower_i, upper_i]; decoupled weight decay on [0, decay_end).
TEST_F(ObjectiveTest, ObjectiveTemporalTermMatchesItsFormula) {
  const auto& m = test_model();
  Rig s(ctx(), m);
  const int64_t K = m.au_count(), B = 2;
  ASSERT_GT(K, 1);
  const float w = 0.7f;
  objective::LossWeights tw;
  tw[Term::Temporal] = w;
  const auto& l = s.obj.layout();
  const int64_t a0 = l.offset_of(Group::Alpha);
  auto anchor = std::vector<float>(size_t(K));
  for (int64_t k = 0; k < K; ++k) anchor[size_t(k)] = 0.1f * float(k % 3);
  for (int with_anchor = 0; with_anchor < 2; ++with_anchor) {
    s.obj.set_temporal_anchor(with_anchor ? anchor : std::vector<float>{});
    const auto g = s.run(ctx(), tw);
    const double value = s.obj.values()[size_t(Term::Temporal)];
    EXPECT_EQ(0, std::memcmp(g.data(), s.run(ctx(), tw).data(), g.size() * 4)) << "bit-identical repeat";
    const auto alpha = s.obj.renderer().alpha.download<float>();
    double want = 0;
    std::vector<double> want_g(size_t(B * K), 0.0);
    for (int64_t b = with_anchor ? 0 : 1; b < B; ++b)
      for (int64_t k = 0; k < K; ++k) {
        const double prev = b ? alpha[size_t((b - 1) * K + k)] : anchor[size_t(k)];
        const double d = alpha[size_t(b * K + k)] - prev;
        want += w / double(B) * d * d;
        want_g[size_t(b * K + k)] += 2 * w / double(B) * d;
        if (b) want_g[size_t((b - 1) * K + k)] -= 2 * w / double(B) * d;
      }
    EXPECT_NEAR(value, want, 1e-5 * want) << (with_anchor ? "anchor" : "no anchor");
    expect_close(std::vector<float>(g.begin() + a0, g.begin() + a0 + B * K), want_g, 1e-5, "alpha gradient");
    for (int gi = 0; gi < render::kGroups; ++gi) {
      if (Group(gi) == Group::Alpha) continue;
      const int64_t o = l.offset[size_t(gi)], n = l.B * l.width[size_t(gi)];
      for (int64_t i = 0; i < n; ++i) ASSERT_EQ(g[size_t(o + i)], 0.0f) << render::group_name(Group(gi));
    }
    // Central differences of the value the GPU reports.
    Tensor coefficients = s.obj.renderer().coefficient_buffer();
    const auto base = coefficients.download<float>();
    for (int64_t i = 0; i < B * K; i += 3) {
      const float h = 1e-2f;
      double v[2];
      for (int side = 0; side < 2; ++side) {
        auto c = base;
        c[size_t(a0 + i)] += side ? h : -h;
        coefficients.upload(c);
        s.run(ctx(), tw);
        v[side] = s.obj.values()[size_t(Term::Temporal)];
      }
      EXPECT_NEAR((v[1] - v[0]) / (2 * h), g[size_t(a0 + i)], 1e-3 + 1e-3 * std::abs(g[size_t(a0 + i)]))
          << "alpha element " << i;
    }
    coefficients.upload(base);
  }
  // The anchor must fit the model's AUs and be finite.
  EXPECT_THROW(s.obj.set_temporal_anchor(std::vector<float>(size_t(K + 1), 0.0f)), InputError);
  EXPECT_THROW(s.obj.set_temporal_anchor(std::vector<float>(size_t(K), NAN)), InputError);
}

// The params term: w / B sum_b |beta_b - beta*_b|^2 + |alpha_b - alpha*_b|^2 against the
// uploaded targets; value and gradient against the formula in double, central differences of
// the GPU value, no gradient outside beta and alpha, bit-identical reruns.
TEST_F(ObjectiveTest, ObjectiveParamsTermMatchesItsFormula) {
  const auto& m = test_model();
  Rig s(ctx(), m);
  const int64_t K = m.au_count(), N = s.obj.target_beta().dim(1), B = 2;
  ASSERT_GT(K, 1);
  ASSERT_GT(N, 1);
  const float w = 0.3f;
  objective::LossWeights pw;
  pw[Term::Params] = w;
  const auto g = s.run(ctx(), pw);
  const double value = s.obj.values()[size_t(Term::Params)];
  EXPECT_EQ(0, std::memcmp(g.data(), s.run(ctx(), pw).data(), g.size() * 4)) << "bit-identical repeat";
  const auto& l = s.obj.layout();
  const auto beta = s.obj.renderer().beta.download<float>(), alpha = s.obj.renderer().alpha.download<float>();
  const auto tb = s.obj.target_beta().download<float>(), ta = s.obj.target_alpha().download<float>();
  double want = 0;
  std::vector<double> gb(size_t(B * N)), ga(size_t(B * K));
  for (int64_t i = 0; i < B * N; ++i) {
    const double d = double(beta[size_t(i)]) - tb[size_t(i)];
    want += w / double(B) * d * d, gb[size_t(i)] = 2 * w / double(B) * d;
  }
  for (int64_t i = 0; i < B * K; ++i) {
    const double d = double(alpha[size_t(i)]) - ta[size_t(i)];
    want += w / double(B) * d * d, ga[size_t(i)] = 2 * w / double(B) * d;
  }
  ASSERT_GT(want, 0.0);
  EXPECT_NEAR(value, want, 1e-5 * want);
  const int64_t b0 = l.offset_of(Group::Beta), a0 = l.offset_of(Group::Alpha);
  expect_close(std::vector<float>(g.begin() + b0, g.begin() + b0 + B * N), gb, 1e-5, "beta gradient");
  expect_close(std::vector<float>(g.begin() + a0, g.begin() + a0 + B * K), ga, 1e-5, "alpha gradient");
  for (int gi = 0; gi < render::kGroups; ++gi) {
    if (Group(gi) == Group::Alpha || Group(gi) == Group::Beta) continue;
    const int64_t o = l.offset[size_t(gi)], n = l.B * l.width[size_t(gi)];
    for (int64_t i = 0; i < n; ++i) ASSERT_EQ(g[size_t(o + i)], 0.0f) << render::group_name(Group(gi));
  }
  Tensor coefficients = s.obj.renderer().coefficient_buffer();
  const auto base = coefficients.download<float>();
  for (int64_t at : {b0, b0 + N + 1, b0 + B * N - 1, a0, a0 + K + 2}) {
    const float h = 1e-2f;
    double v[2];
    for (int side = 0; side < 2; ++side) {
      auto c = base;
      c[size_t(at)] += side ? h : -h;
      coefficients.upload(c);
      s.run(ctx(), pw);
      v[side] = s.obj.values()[size_t(Term::Params)];
    }
    EXPECT_NEAR((v[1] - v[0]) / (2 * h), g[size_t(at)], 1e-3 + 1e-3 * std::abs(g[size_t(at)])) << "element " << at;
  }
  coefficients.upload(base);
}

// freeze_eta: with the AU blendshapes of a fixed eta materialised, every term's value and the
// gradient of every group but eta (then zero) are those of the general chain; images with
// different eta are refused (the general chain stays).
TEST_F(ObjectiveTest, ObjectiveWithFrozenEtaMatchesTheGeneralChain) {
  const auto& m = test_model();
  Rig s(ctx(), m);
  EXPECT_FALSE(s.obj.freeze_eta(s.obj.renderer().coefficients())) << "the rig's images have different eta";
  EXPECT_FALSE(s.obj.eta_frozen());
  const auto faces = random_faces(m, 2, 40, 9);
  for (int64_t b = 0; b < 2; ++b) {
    auto f = faces[size_t(b)];
    f.eta = faces[0].eta;
    s.obj.renderer().set_params(b, f);
  }
  objective::LossWeights w = all_terms();
  w[Term::Deformation] = 0;  // L_G reads eta itself; without it no term but the chain sees eta
  const auto g_general = s.run(ctx(), w);
  const auto v_general = s.obj.values();
  ASSERT_TRUE(s.obj.freeze_eta(s.obj.renderer().coefficients()));
  const auto g_frozen = s.run(ctx(), w);
  const auto v_frozen = s.obj.values();
  EXPECT_EQ(0, std::memcmp(g_frozen.data(), s.run(ctx(), w).data(), g_frozen.size() * 4)) << "bit-identical repeat";
  for (int t = 0; t < objective::kTerms; ++t)
    EXPECT_NEAR(v_frozen[size_t(t)], v_general[size_t(t)], 1e-4 * std::abs(v_general[size_t(t)]) + 1e-9)
        << objective::term_name(Term(t));
  const auto& l = s.obj.layout();
  for (int gi = 0; gi < render::kGroups; ++gi) {
    const int64_t o = l.offset[size_t(gi)], n = l.B * l.width[size_t(gi)];
    if (Group(gi) == Group::Eta) {
      for (int64_t i = 0; i < n; ++i) ASSERT_EQ(g_frozen[size_t(o + i)], 0.0f) << "eta's gradient is not computed";
      continue;
    }
    expect_close(std::vector<float>(g_frozen.begin() + o, g_frozen.begin() + o + n),
                 std::vector<double>(g_general.begin() + o, g_general.begin() + o + n), 1e-3,
                 render::group_name(Group(gi)));
  }
  s.obj.unfreeze_eta();
  const auto g_again = s.run(ctx(), w);
  EXPECT_EQ(0, std::memcmp(g_again.data(), g_general.data(), g_again.size() * 4)) << "unfrozen: the general chain";
}

// l2_reg: lambda / B |x|^2 with its gradient added.
}  // namespace
}  // namespace auface::test
