// AdamW with per-element rules (engine/nn/optim.h), as the fit uses it: the learning-rate
// scale, freezing and bounds follow their formulas.
#include <cmath>
#include <vector>

#include "nn/optim.h"
#include "op_check.h"
#include "vk_test.h"

namespace auface::test {
namespace {

class OptimTest : public VkTest {};

TEST_F(OptimTest, AdamWRulesScaleFreezeAndBoundTheStep) {
  const int64_t n = 96;
  const auto x = randn_f32(n, 11, 0.5), g0 = randn_f32(n, 12, 1.0);
  Tensor tx = Tensor::from<float>(ctx(), to_f32(x), {n}, "x");
  Tensor tg = Tensor::from<float>(ctx(), to_f32(g0), {n}, "g");
  nn::AdamW opt(ctx(), n, n / 2, nn::AdamWOptions{0.1f, 0.9f, 0.999f, 1e-8f, 0.1f, 0.0f});
  std::vector<nn::ElementRule> rules(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    if (i % 3 == 1) rules[size_t(i)].lr_scale = 2.0f;
    if (i % 3 == 2) rules[size_t(i)] = nn::ElementRule{1.0f, 0.0f, 0.3f};
    if (i % 8 == 7) rules[size_t(i)].lr_scale = 0.0f;
  }
  opt.set_rules(rules);
  vk::Recorder rec(ctx());
  rec.begin();
  opt.record(rec, tx, tg);
  rec.end();
  rec.run();
  const auto got = tx.download<float>(), m = opt.m().download<float>();
  int low = 0, high = 0;
  for (int64_t i = 0; i < n; ++i) {
    const auto& r = rules[size_t(i)];
    const double g = g0[i], adam = (0.1 * g / 0.1) / (std::sqrt(0.001 * g * g / 0.001) + 1e-8);
    const double wd = i < n / 2 ? 0.1 : 0.0;
    double want = x[i] - 0.1 * r.lr_scale * (adam + wd * x[i]);
    if (r.lr_scale == 0) {
      ASSERT_EQ(got[i], float(x[i])) << i;
      ASSERT_EQ(m[i], 0.0f) << "frozen moments " << i;
      continue;
    }
    want = std::clamp(want, double(r.lower), double(r.upper));
    low += want == 0.0;
    high += want == double(r.upper);
    ASSERT_NEAR(got[i], want, 1e-5) << i;
  }
  EXPECT_GT(low, 3);  // the random start reaches both bounds
  EXPECT_GT(high, 1);
  EXPECT_THROW(opt.set_rules(std::vector<nn::ElementRule>(size_t(n), nn::ElementRule{1.0f, 1.0f, 0.0f})), InputError);
  EXPECT_THROW(opt.set_rules(std::vector<nn::ElementRule>(3)), InputError);
  opt.reset();
  EXPECT_EQ(opt.status().step, 0u);
  for (float v : opt.v().download<float>()) ASSERT_EQ(v, 0.0f);
}

// The temporal term over the two faces as consecutive frames: w / B sum_b |alpha_b -
// alpha_{b-1}|^2 from b = 1, or from b = 0 against an anchor; its value and gradient against
// the formula in double, central differences of the GPU value, and bit-identical reruns.

}  // namespace
}  // namespace auface::test
