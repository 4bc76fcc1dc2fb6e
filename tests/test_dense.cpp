// Kernels against CPU references: axpy, deterministic sum (bit-exact replay), SGEMM.
#include <cmath>
#include <cstring>

#include "ops/elementwise.h"
#include "ops/gemm.h"
#include "ops/reduce.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=DenseTest.*): VkTest fails any validation message.
class DenseTest : public VkTest {};

float run_sum(vk::Context& c, const Tensor& x) {
  Tensor out = Tensor::empty(c, {1}, DType::f32, "sum");
  Tensor scratch = ops::make_sum_scratch(c, x.numel());
  vk::Recorder rec(c);
  rec.begin();
  ops::sum(rec, x, out, scratch);
  rec.end();
  rec.run();
  return out.download<float>()[0];
}

// The exact float order of shaders/reduce_sum.comp for one group.
float replay_group(const float* x, uint32_t n) {
  float s[256];
  for (uint32_t t = 0; t < 256; ++t) {
    float a[4] = {0, 0, 0, 0};
    for (uint32_t i = t; i < n; i += 1024)
      for (uint32_t j = 0; j < 4; ++j)
        if (i + 256 * j < n) a[j] += x[i + 256 * j];
    s[t] = (a[0] + a[1]) + (a[2] + a[3]);
  }
  for (uint32_t w = 128; w > 0; w >>= 1)
    for (uint32_t t = 0; t < w; ++t) s[t] += s[t + w];
  return s[0];
}

// ... and of shaders/reduce_sum_vec4.comp (n4 vec4s).
float replay_group_vec4(const float* x, uint32_t n4) {
  float s[256];
  for (uint32_t t = 0; t < 256; ++t) {
    float a0[4] = {0, 0, 0, 0}, a1[4] = {0, 0, 0, 0};
    for (uint32_t i = t; i < n4; i += 512) {
      for (int l = 0; l < 4; ++l) a0[l] += x[4 * i + l];
      if (i + 256 < n4)
        for (int l = 0; l < 4; ++l) a1[l] += x[4 * (i + 256) + l];
    }
    float a[4];
    for (int l = 0; l < 4; ++l) a[l] = a0[l] + a1[l];
    s[t] = (a[0] + a[1]) + (a[2] + a[3]);
  }
  for (uint32_t w = 128; w > 0; w >>= 1)
    for (uint32_t t = 0; t < w; ++t) s[t] += s[t + w];
  return s[0];
}

float replay_sum(const std::vector<float>& x) {
  const auto plan = ops::sum_plan(static_cast<int64_t>(x.size()), x.size() % 4 == 0);
  const size_t unit = plan.vec4 ? 4 : 1, units = x.size() / unit;
  std::vector<float> partial(plan.groups);
  for (uint32_t g = 0; g < plan.groups; ++g) {
    const size_t begin = size_t(g) * plan.chunk;
    const uint32_t len = static_cast<uint32_t>(std::min(units, begin + plan.chunk) - begin);
    partial[g] = plan.vec4 ? replay_group_vec4(x.data() + begin * unit, len) : replay_group(x.data() + begin, len);
  }
  return plan.groups == 1 ? partial[0] : replay_group(partial.data(), plan.groups);
}

TEST_F(DenseTest, AxpyMatchesCpuOnBothPaths) {
  for (int64_t n : {1, 3, 4, 1023, 1024, 4097, 1 << 18}) {
    auto xv = random_floats(n, 10 + uint32_t(n)), yv = random_floats(n, 20 + uint32_t(n));
    Tensor x = Tensor::from<float>(ctx(), xv, {n}, "x");
    Tensor y = Tensor::from<float>(ctx(), yv, {n}, "y");
    vk::Recorder rec(ctx());
    rec.begin();
    ops::axpy(rec, -0.75f, x, y);
    rec.end();
    rec.run();
    auto got = y.download<float>();
    for (int64_t i = 0; i < n; ++i) {
      const double want = double(yv[i]) + double(-0.75f) * double(xv[i]);
      ASSERT_NEAR(got[i], want, 1e-6 * (1 + std::abs(want))) << "n=" << n << " i=" << i;
    }
  }
}

TEST_F(DenseTest, SumIsBitExactReplayOfItsDocumentedOrder) {
  for (int64_t n : {1, 4, 7, 256, 1025, 16384, 16385, 16388, 100000, (1 << 20) + 3, 5000000}) {
    auto v = random_floats(n, 100 + uint32_t(n), 0.0f, 1.0f);
    Tensor x = Tensor::from<float>(ctx(), v, {n}, "x");
    const float gpu = run_sum(ctx(), x);
    const float cpu = replay_sum(v);
    EXPECT_EQ(gpu, cpu) << "n=" << n << ": the GPU must add in exactly the documented order";
    double exact = 0;
    for (float f : v) exact += f;
    EXPECT_NEAR(gpu, exact, 1e-5 * exact) << "n=" << n;
  }
}

TEST_F(DenseTest, SumIsDeterministicAcrossRuns) {
  const int64_t n = 3000001;
  Tensor x = Tensor::from<float>(ctx(), random_floats(n, 5, -1e3f, 1e3f), {n}, "x");
  const float a = run_sum(ctx(), x), b = run_sum(ctx(), x);
  uint32_t ba, bb;
  std::memcpy(&ba, &a, 4);
  std::memcpy(&bb, &b, 4);
  EXPECT_EQ(ba, bb);
}

// Aligned shapes take the cpu build's vec4 kernel, the others the staged core (ops::gemm).
void check_gemm(vk::Context& ctx) {
  struct Case {
    int64_t M, N, K;
    float alpha, beta;
  };
  for (const Case& c : {Case{1, 1, 1, 1, 0}, Case{65, 33, 17, 1, 0}, Case{68, 36, 20, 1, 0},
                        Case{128, 128, 128, 0.5f, 2.0f}, Case{100, 70, 300, -1, 1}}) {
    auto av = random_floats(c.M * c.K, 1), bv = random_floats(c.K * c.N, 2), cv = random_floats(c.M * c.N, 3);
    Tensor A = Tensor::from<float>(ctx, av, {c.M, c.K}, "A");
    Tensor B = Tensor::from<float>(ctx, bv, {c.K, c.N}, "B");
    Tensor C = Tensor::from<float>(ctx, cv, {c.M, c.N}, "C");
    vk::Recorder rec(ctx);
    rec.begin();
    ops::gemm(rec, A, B, C, c.alpha, c.beta);
    rec.end();
    rec.run();
    auto got = C.download<float>();
    for (int64_t i = 0; i < c.M; ++i)
      for (int64_t j = 0; j < c.N; ++j) {
        double acc = 0, mag = 0;
        for (int64_t k = 0; k < c.K; ++k) {
          acc += double(av[i * c.K + k]) * bv[k * c.N + j];
          mag += std::abs(double(av[i * c.K + k]) * bv[k * c.N + j]);
        }
        const double want = c.alpha * acc + c.beta * cv[i * c.N + j];
        const double tol = 1e-5 * (std::abs(c.alpha) * mag + std::abs(c.beta * cv[i * c.N + j]) + 1e-3);
        ASSERT_NEAR(got[i * c.N + j], want, tol) << c.M << "x" << c.N << "x" << c.K << " at " << i << "," << j;
      }
  }
}

TEST_F(DenseTest, GemmMatchesCpu) { check_gemm(ctx()); }

TEST_F(DenseTest, GemmGpuBuildMatchesCpu) {
  check_gemm(gpu_variant_context());
  expect_no_validation_messages(gpu_variant_context());
}

TEST_F(DenseTest, GemmRejectsShapesThatDoNotChain) {
  Tensor A = Tensor::empty(ctx(), {4, 5}, DType::f32, "A");
  Tensor B = Tensor::empty(ctx(), {6, 3}, DType::f32, "B");
  Tensor C = Tensor::empty(ctx(), {4, 3}, DType::f32, "C");
  vk::Recorder rec(ctx());
  rec.begin();
  EXPECT_THROW(ops::gemm(rec, A, B, C), InputError);
  rec.end();
}

}  // namespace
}  // namespace auface::test
