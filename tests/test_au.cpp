// AU-aware terms: the prior, label/correlation/identity losses, detection metrics.
#include <cmath>
#include <cstring>
#include <fstream>

#include "au/detect.h"
#include "au/prior.h"
#include "op_check.h"
#include "ops/au_losses.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=AuTest.*): VkTest fails any validation message.
class AuTest : public VkTest {};

std::vector<float> f32(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }
std::string tmp(const std::string& n) { return ::testing::TempDir() + "au_" + n; }

TEST(AuPrior, DataFreeTablesSumToOneAndSatisfyTable1) {
  const au::Prior p = au::build_prior();
  ASSERT_EQ(p.pairs.size(), 8u);
  for (const auto& t : p.pairs) {
    EXPECT_NEAR(t.p[0][0] + t.p[0][1] + t.p[1][0] + t.p[1][1], 1.0, 1e-12);
    const double i_given_j = t.cond(1, 1), j_given_i = t.p[1][1] / (t.p[1][0] + t.p[1][1]);
    if (au::positively_correlated(t.i, t.j)) {
      EXPECT_GT(i_given_j, 0.5) << t.i << "," << t.j;
      EXPECT_GT(j_given_i, 0.5) << t.i << "," << t.j;
    } else {
      EXPECT_LT(i_given_j, 0.5) << t.i << "," << t.j;
      EXPECT_LT(j_given_i, 0.5) << t.i << "," << t.j;
    }
  }
  // Round trip through the file format.
  au::save_prior(p, tmp("prior.json"));
  const au::Prior q = au::load_prior(tmp("prior.json"));
  for (size_t k = 0; k < p.pairs.size(); ++k) EXPECT_NEAR(q.pairs[k].p[1][1], p.pairs[k].p[1][1], 1e-12);
  std::ofstream(tmp("bad.json")) << R"({"format": "something-else"})";
  EXPECT_THROW(au::load_prior(tmp("bad.json")), InputError);
}

TEST(AuPrior, ShippedDefaultMatchesTheBuilder) {
  const au::Prior shipped = au::load_prior(AUFACE_ASSETS_DIR "/au_prior.json");
  const au::Prior built = au::build_prior();
  EXPECT_NE(shipped.source.find("data-free"), std::string::npos);
  for (size_t k = 0; k < built.pairs.size(); ++k)
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) EXPECT_NEAR(shipped.pairs[k].p[a][b], built.pairs[k].p[a][b], 1e-9);
}

TEST(AuPrior, FromLabelsCountsCodedRowsWithSmoothing) {
  {
    std::ofstream f(tmp("labels.csv"));
    f << "frame,AU1,AU2,AU4,AU6,AU7,AU12,AU15,AU17,AU23\n";
    f << "1,1,1,0,0,0,0,0,0,0\n2,1,1,0,0,0,1,0,0,0\n3,0,0,0,0,0,1,0,0,1\n4,9,1,0,0,0,0,0,0,0\n5,0,1,0,0,0,0,0,0,0\n";
  }
  const au::Prior p = au::prior_from_labels({tmp("labels.csv")}, 1.0);
  const auto& t = p.pair(1, 2);  // coded rows: (1,1), (1,1), (0,0), (0,1); row 4 has AU1 = 9
  EXPECT_NEAR(t.p[1][1], (2 + 1) / 8.0, 1e-12);
  EXPECT_NEAR(t.p[0][0], (1 + 1) / 8.0, 1e-12);
  EXPECT_NEAR(t.p[0][1], (1 + 1) / 8.0, 1e-12);
  EXPECT_NEAR(t.p[1][0], (0 + 1) / 8.0, 1e-12);
  std::ofstream(tmp("nocol.csv")) << "frame,AU1\n1,0\n";
  EXPECT_THROW(au::prior_from_labels({tmp("nocol.csv")}), InputError);
  std::ofstream(tmp("badval.csv")) << "AU1,AU2,AU4,AU6,AU7,AU12,AU15,AU17\n1,2,0,0,0,0,0,0\n";
  EXPECT_THROW(au::prior_from_labels({tmp("badval.csv")}), InputError);
}

const std::vector<int32_t> kAus = {1, 2, 4, 6, 7, 10, 12, 14, 15, 17, 23, 24};

TEST(AuLossesRef, GradientsMatchCentralDifferences) {
  const ops::AuProbability f;
  const int64_t B = 3, K = 12;
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.15, 0.1);
  std::vector<double> alpha(B * K), labels(B * K);
  for (auto& a : alpha) a = g(rng);
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = i % 5 == 0 ? 9 : (i % 3 == 0);
  const auto pairs = au::corr_pairs(au::build_prior(), kAus);
  ASSERT_EQ(pairs.size(), 8u);
  std::vector<double> gl, gc, d;
  ops::ref::au_label_loss(alpha, labels, f, 1.3, gl);
  ops::ref::au_corr_loss(B, K, alpha, pairs, f, 0.7, gc);
  expect_gradient("label loss", alpha, gl,
                  [&](const std::vector<double>& x) { return ops::ref::au_label_loss(x, labels, f, 1.3, d); },
                  {1e-6, 1e-5});
  expect_gradient("corr loss", alpha, gc,
                  [&](const std::vector<double>& x) { return ops::ref::au_corr_loss(B, K, x, pairs, f, 0.7, d); },
                  {1e-6, 1e-5});
  for (size_t i = 0; i < alpha.size(); ++i) {
    if (labels[i] == 9) { EXPECT_EQ(gl[i], 0.0) << "not-coded labels are masked out, not treated as 0"; }
  }
  const int64_t N = 5, F = 3;
  std::vector<double> beta(2 * F * N);
  for (auto& x : beta) x = g(rng);
  for (int64_t n = 0; n < N; ++n) beta[1 * N + n] = beta[0 * N + n];  // two identical: the norm at zero
  std::vector<double> gb;
  ops::ref::id_consistency_loss(2 * F, N, F, beta, 0.9, gb);
  for (double x : gb) ASSERT_TRUE(std::isfinite(x));
  expect_gradient("beta", beta, gb,
                  [&](const std::vector<double>& x) { return ops::ref::id_consistency_loss(2 * F, N, F, x, 0.9, d); },
                  {1e-6, 1e-5, 1, size_t(2 * N)});
}

TEST_F(AuTest, AuLossesMatchReferenceOnTheGpu) {
  const ops::AuProbability f;
  const int64_t B = 4, K = 12, N = 7, F = 2;
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0.15, 0.1);
  std::vector<double> alpha(B * K), labels(B * K), beta(B * N);
  for (auto& a : alpha) a = float(g(rng));
  for (auto& b : beta) b = float(g(rng));
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = i % 7 == 0 ? 9 : (i % 2 == 0);
  const au::Prior prior = au::build_prior();
  const auto tables = ops::make_au_corr_tables(ctx(), au::corr_pairs(prior, kAus));
  Tensor ta = Tensor::from<float>(ctx(), f32(alpha), {B, K}, "alpha"),
         tl = Tensor::from<float>(ctx(), f32(labels), {B, K}, "labels");
  Tensor tb = Tensor::from<float>(ctx(), f32(beta), {B, N}, "beta");
  Tensor ga = Tensor::empty(ctx(), {B, K}, DType::f32, "galpha"),
         gb = Tensor::empty(ctx(), {B, N}, DType::f32, "gbeta");
  Tensor l1 = Tensor::empty(ctx(), {1}, DType::f32, "l1"), l2 = Tensor::empty(ctx(), {1}, DType::f32, "l2"),
         l3 = Tensor::empty(ctx(), {1}, DType::f32, "l3");
  ga.fill(0.0f);
  gb.fill(0.0f);
  vk::Recorder rec(ctx());
  rec.begin();
  ops::au_label_loss(rec, ta, tl, f, 1.5f, ga, l1);
  ops::au_corr_loss(rec, ta, tables, f, 0.5f, ga, l2);
  ops::id_consistency_loss(rec, tb, F, 0.8f, gb, l3);
  rec.end();
  rec.run();
  std::vector<double> g1, g2, g3;
  const double r1 = ops::ref::au_label_loss(alpha, labels, f, 1.5, g1);
  const double r2 = ops::ref::au_corr_loss(B, K, alpha, au::corr_pairs(prior, kAus), f, 0.5, g2);
  const double r3 = ops::ref::id_consistency_loss(B, N, F, beta, 0.8, g3);
  EXPECT_NEAR(l1.download<float>()[0], r1, 1e-5 * r1);
  EXPECT_NEAR(l2.download<float>()[0], r2, 1e-4 * r2 + 1e-7);
  EXPECT_NEAR(l3.download<float>()[0], r3, 1e-5 * r3);
  const auto gag = ga.download<float>(), gbg = gb.download<float>();
  for (size_t i = 0; i < gag.size(); ++i) ASSERT_NEAR(gag[i], g1[i] + g2[i], 1e-4 * (1 + std::abs(g1[i] + g2[i]))) << i;
  for (size_t i = 0; i < gbg.size(); ++i) ASSERT_NEAR(gbg[i], g3[i], 1e-5 * (1 + std::abs(g3[i]))) << i;
}

// Gradient steps on L_au-corr alone: AU2 rises with AU1 (positive pair); AU15 falls with AU12.
TEST(AuLossesRef, ThePriorPullsPairsTogetherAndApart) {
  const ops::AuProbability f;
  const auto pairs = au::corr_pairs(au::build_prior(), kAus);
  auto run = [&](int hi_au, int lo_au, double p_hi, double p_lo) {
    std::vector<double> alpha(kAus.size(), f.tau - 3 * f.eps);  // the rest: off
    auto idx = [&](int au) { return size_t(std::find(kAus.begin(), kAus.end(), au) - kAus.begin()); };
    alpha[idx(hi_au)] = f.tau + f.eps * std::log(p_hi / (1 - p_hi));
    alpha[idx(lo_au)] = f.tau + f.eps * std::log(p_lo / (1 - p_lo));
    const double before = f(alpha[idx(lo_au)]);
    std::vector<double> g;
    for (int step = 0; step < 50; ++step) {
      ops::ref::au_corr_loss(1, int64_t(kAus.size()), alpha, pairs, f, 1.0, g);
      const size_t k = idx(lo_au);
      alpha[k] -= 1e-3 * g[k];  // only the second AU moves
    }
    return f(alpha[idx(lo_au)]) - before;
  };
  EXPECT_GT(run(1, 2, 0.9, 0.1), 0.0) << "AU1 on should raise AU2";
  EXPECT_LT(run(12, 15, 0.9, 0.6), 0.0) << "AU12 on should lower AU15";
}

TEST(AuDetect, F1OnHandMadeTables) {
  // 2 AUs, 6 frames; label 9 entries are excluded.
  const std::vector<int> pred = {1, 0, 1, 1, 0, 0, 1, 1, 0, 1, 1, 0};
  const std::vector<float> lab = {1, 0, 0, 1, 9, 0, 1, 1, 0, 9, 1, 1};
  const auto s = au::score(pred, lab, 2);
  // AU a (even entries): pred 1,1,0,1,0,1 vs lab 1,0,9,1,0,1 -> TP 3 (f0,f3,f5), FP 1 (f1), FN 0
  EXPECT_EQ(s[0].tp, 3);
  EXPECT_EQ(s[0].fp, 1);
  EXPECT_EQ(s[0].fn, 0);
  EXPECT_NEAR(s[0].f1(), 6.0 / 7.0, 1e-12);
  // AU b (odd entries): pred 0,1,0,1,1,0 vs lab 0,1,0,1,9,1 -> TP 2, FP 0, FN 1
  EXPECT_NEAR(s[1].f1(), 4.0 / 5.0, 1e-12);
  EXPECT_NEAR(au::average_f1(s), 0.5 * (6.0 / 7.0 + 0.8), 1e-12);
  // A third AU with true negatives only has no F1: the mean leaves it out; one false positive
  // makes it 0 and counts.
  auto s3 = s;
  s3.push_back(au::AuScore{});
  s3.back().tn = 6;
  EXPECT_NEAR(au::average_f1(s3), 0.5 * (6.0 / 7.0 + 0.8), 1e-12);
  s3.back().fp = 1;
  EXPECT_NEAR(au::average_f1(s3), (6.0 / 7.0 + 0.8) / 3.0, 1e-12);
  const auto d = au::detect({0.15f, 0.3f, 0.0f}, ops::AuProbability{});
  EXPECT_EQ(d.occurrence, (std::vector<int>{0, 1, 0}));  // p(tau) = 0.5 is not > 0.5
  EXPECT_NEAR(d.probability[0], 0.5, 1e-12);
}

// The person's neutral: per AU a quantile of the faces' alphas (linear between order
// statistics); detection relative to it clamps at 0 and keeps the fitted alpha as raw.
TEST(AuDetect, PersonNeutralIsAQuantileAndDetectionIsRelativeToIt) {
  // Five faces, two AUs: AU a rests at 0.2 (and smiles to 0.9), AU b sorted 0, 0.1, 0.3, 0.4, 1.
  const std::vector<std::vector<float>> alphas = {
      {0.2f, 0.4f}, {0.9f, 0.0f}, {0.2f, 1.0f}, {0.25f, 0.1f}, {0.2f, 0.3f}};
  const auto q0 = au::person_neutral(alphas, 0.0);
  EXPECT_NEAR(q0[0], 0.2, 1e-6);
  EXPECT_NEAR(q0[1], 0.0, 1e-6);
  // quantile 0.1 of 5 values: position 0.4 between the first two order statistics.
  const auto q = au::person_neutral(alphas, 0.1);
  EXPECT_NEAR(q[0], 0.2, 1e-6);
  EXPECT_NEAR(q[1], 0.04, 1e-6);
  EXPECT_NEAR(au::person_neutral(alphas, 0.5)[1], 0.3, 1e-6);  // the median
  const auto d = au::detect({0.9f, 0.02f}, ops::AuProbability{}, q);
  EXPECT_NEAR(d.intensity[0], 0.7, 1e-6);
  EXPECT_EQ(d.intensity[1], 0.0);  // below the neutral: no motion, not a negative one
  EXPECT_NEAR(d.raw[0], 0.9, 1e-6);
  EXPECT_NEAR(d.raw[1], 0.02, 1e-6);
  EXPECT_EQ(d.occurrence, (std::vector<int>{1, 0}));
  // Without a neutral, intensity and raw are alpha.
  const auto plain = au::detect({0.9f, 0.02f}, ops::AuProbability{});
  EXPECT_NEAR(plain.intensity[1], 0.02, 1e-6);
  EXPECT_EQ(plain.intensity, plain.raw);
  // Bad input is refused with a message, not a crash.
  EXPECT_THROW(au::person_neutral({}, 0.1), InputError);
  EXPECT_THROW(au::person_neutral(alphas, 1.0), InputError);
  EXPECT_THROW(au::person_neutral({{0.1f, 0.2f}, {0.1f}}, 0.1), InputError);
  EXPECT_THROW(au::detect({0.1f}, ops::AuProbability{}, q), InputError);
}

}  // namespace
}  // namespace auface::test

#include "model/device_model.h"
#include "model_fixtures.h"
#include "ops/deformation.h"

namespace auface::test {
namespace {

TEST(DeformationRef, GradientsMatchCentralDifferences) {
  const auto& m = test_model();
  const int64_t B = 1, N = m.identity_modes(), K = m.au_count(), M = m.expression_shapes();
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 0.5);
  std::vector<double> beta(B * N), eta(B * K * M);
  for (auto& x : beta) x = g(rng);
  for (int64_t i = 0; i < B * K * M; ++i) eta[i] = m.au_template_weights[i % (K * M)] + 0.3 * g(rng);
  std::vector<double> gb, ge, d1, d2;
  ops::ref::deformation_loss(m, B, beta, eta, 1.0, gb, ge);
  auto L = [&](const std::vector<double>& b, const std::vector<double>& e) {
    return ops::ref::deformation_loss(m, B, b, e, 1.0, d1, d2);
  };
  expect_gradient("beta", beta, gb, [&](const std::vector<double>& x) { return L(x, eta); }, {1e-6, 1e-5});
  expect_gradient("eta", eta, ge, [&](const std::vector<double>& x) { return L(beta, x); }, {1e-6, 1e-5, 5});
}

TEST(DeformationRef, ZeroForTheTemplatesAndInvariantToRigidMotion) {
  model::FaceModel m = test_model();
  std::fill(m.au_masks.begin(), m.au_masks.end(), 1.0f);  // unmasked: the subject's B_au can equal the template
  std::vector<double> beta(m.identity_modes(), 0.0), eta(m.au_template_weights.begin(), m.au_template_weights.end());
  std::vector<double> gb, ge;
  EXPECT_LT(ops::ref::deformation_loss(m, 1, beta, eta, 1.0, gb, ge), 1e-5) << "subject blendshapes = templates";
  // A rigid motion of source and deformed maps G to R G R^T; applied to subject and template
  // alike, |G - G0|_F is unchanged.
  const auto& t = test_model();
  std::vector<double> src(t.mean.begin(), t.mean.end()), dst(src), tdst(src);
  for (size_t i = 0; i < dst.size(); ++i) {
    dst[i] += 1.3 * t.exp_basis[i];
    tdst[i] += t.au_templates[i];
  }
  const double c = std::cos(0.7), s = std::sin(0.7);
  auto move = [&](std::vector<double> P) {
    for (size_t v = 0; v < P.size() / 3; ++v) {
      const double x = P[3 * v], z = P[3 * v + 2];
      P[3 * v] = c * x + s * z + 3.0;
      P[3 * v + 2] = -s * x + c * z - 1.0;
      P[3 * v + 1] += 2.0;
    }
    return P;
  };
  const auto G = ops::ref::deformation_gradients(src, dst, t.triangles),
             G0 = ops::ref::deformation_gradients(src, tdst, t.triangles);
  const auto Gm = ops::ref::deformation_gradients(move(src), move(dst), t.triangles),
             G0m = ops::ref::deformation_gradients(move(src), move(tdst), t.triangles);
  for (size_t tri = 0; tri < G.size() / 9; ++tri) {
    double a = 0, b = 0;
    for (int e = 0; e < 9; ++e) {
      a += (G[9 * tri + e] - G0[9 * tri + e]) * (G[9 * tri + e] - G0[9 * tri + e]);
      b += (Gm[9 * tri + e] - G0m[9 * tri + e]) * (Gm[9 * tri + e] - G0m[9 * tri + e]);
    }
    ASSERT_NEAR(std::sqrt(a), std::sqrt(b), 1e-9 * (1 + std::sqrt(a))) << tri;
  }
}

TEST_F(AuTest, DeformationLossMatchesReferenceAndIsDeterministic) {
  const auto& m = test_model();
  const auto dm = model::upload_model(ctx(), m);
  const int64_t B = 2, N = dm.N, K = dm.K, M = dm.M;
  std::mt19937 rng(6);
  std::normal_distribution<double> g(0.0, 0.5);
  std::vector<double> beta(B * N), eta(B * K * M);
  for (auto& x : beta) x = float(g(rng));
  for (int64_t i = 0; i < B * K * M; ++i) eta[i] = float(m.au_template_weights[i % (K * M)] + 0.3 * g(rng));
  const auto topo = ops::make_vertex_triangles(ctx(), m.triangles, m.vertices);
  const auto tmpl = ops::make_dg_template(ctx(), m);
  const auto scratch = ops::make_dg_scratch(ctx(), dm, B);
  Tensor tb = Tensor::from<float>(ctx(), f32(beta), {B, N}, "beta"),
         te = Tensor::from<float>(ctx(), f32(eta), {B, K, M}, "eta");
  Tensor gb = Tensor::empty(ctx(), {B, N}, DType::f32, "gbeta"),
         ge = Tensor::empty(ctx(), {B, K, M}, DType::f32, "geta");
  Tensor loss = Tensor::empty(ctx(), {1}, DType::f32, "loss");
  vk::Recorder rec(ctx());
  rec.begin();
  rec.fill(gb, 0);
  rec.fill(ge, 0);
  ops::deformation_loss(rec, {dm, topo, tmpl}, tb, te, 2.0f, gb, ge, loss, scratch);
  rec.end();
  rec.run();
  std::vector<double> rb, re;
  const double L = ops::ref::deformation_loss(m, B, beta, eta, 2.0, rb, re);
  EXPECT_NEAR(loss.download<float>()[0], L, 1e-4 * L);
  const auto gbv = gb.download<float>(), gev = ge.download<float>();
  expect_close(gbv, rb, 1e-3, "gbeta");
  expect_close(gev, re, 1e-3, "geta");
  rec.run();
  expect_same_bits("geta", gev, ge.download<float>());
}

}  // namespace
}  // namespace auface::test
