// Recording, automatic barriers, resubmission, timestamps, folded grids.
#include <chrono>
#include <cstring>

#include "ops/elementwise.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=RecorderTest.*): VkTest fails any validation message.
class RecorderTest : public VkTest {};

TEST_F(RecorderTest, ThousandDependentDispatchesInOneSubmission) {
  const int64_t n = 4099;  // not a multiple of 4: the scalar kernel
  Tensor x = Tensor::empty(ctx(), {n}, DType::f32, "ones");
  Tensor y = Tensor::empty(ctx(), {n}, DType::f32, "acc");
  x.fill(1.0f);
  y.fill(0.0f);
  vk::Recorder rec(ctx());
  rec.begin();
  for (int i = 0; i < 1000; ++i) ops::axpy(rec, 1.0f, x, y);
  rec.end();
  EXPECT_EQ(rec.dispatch_count(), 1000u);
  EXPECT_EQ(rec.barrier_count(), 999u) << "each axpy reads what the previous one wrote";
  rec.run();
  auto got = y.download<float>();
  for (int64_t i = 0; i < n; ++i) ASSERT_EQ(got[i], 1000.0f) << "element " << i;
  rec.run();  // the same recording, submitted again
  got = y.download<float>();
  EXPECT_EQ(got.front(), 2000.0f);
  EXPECT_EQ(got.back(), 2000.0f);
}

TEST_F(RecorderTest, IndependentDispatchesGetNoBarrier) {
  Tensor x = Tensor::from<float>(ctx(), random_floats(1024, 1), {1024}, "x");
  std::vector<Tensor> ys;
  for (int i = 0; i < 4; ++i) {
    ys.push_back(Tensor::empty(ctx(), {1024}, DType::f32, "y" + std::to_string(i)));
    ys.back().fill(0.0f);
  }
  vk::Recorder rec(ctx());
  rec.begin();
  for (int i = 0; i < 4; ++i) ops::axpy(rec, float(i + 1), x, ys[i]);  // all read x, each writes its own y
  EXPECT_EQ(rec.barrier_count(), 0u);
  ops::axpy(rec, 1.0f, ys[0], ys[1]);  // reads y0 (written) -> barrier
  EXPECT_EQ(rec.barrier_count(), 1u);
  rec.end();
  rec.run();
  auto xv = x.download<float>();
  auto y1 = ys[1].download<float>();
  for (int i = 0; i < 1024; ++i) ASSERT_FLOAT_EQ(y1[i], 3.0f * xv[i]);
}

TEST_F(RecorderTest, WriteAfterReadInsertsBarrier) {
  Tensor a = Tensor::from<float>(ctx(), std::vector<float>(64, 1.0f), {64}, "a");
  Tensor b = Tensor::from<float>(ctx(), std::vector<float>(64, 0.0f), {64}, "b");
  Tensor c = Tensor::from<float>(ctx(), std::vector<float>(64, 5.0f), {64}, "c");
  vk::Recorder rec(ctx());
  rec.begin();
  ops::axpy(rec, 1.0f, a, b);  // reads a
  ops::axpy(rec, 1.0f, c, a);  // writes a: must wait for the read
  rec.end();
  EXPECT_EQ(rec.barrier_count(), 1u);
  rec.run();
  EXPECT_EQ(b.download<float>()[0], 1.0f);
  EXPECT_EQ(a.download<float>()[0], 6.0f);
}

TEST_F(RecorderTest, DisjointViewsOfOneBufferNeedNoBarrier) {
  Tensor big = Tensor::empty(ctx(), {2, 256}, DType::f32, "big");
  big.fill(0.0f);
  Tensor x = Tensor::from<float>(ctx(), std::vector<float>(256, 2.0f), {256}, "x");
  vk::Recorder rec(ctx());
  rec.begin();
  ops::axpy(rec, 1.0f, x, big.slice(0, 1).reshape({256}));
  ops::axpy(rec, 1.0f, x, big.slice(1, 2).reshape({256}));
  EXPECT_EQ(rec.barrier_count(), 0u);
  rec.end();
  rec.run();
  auto v = big.download<float>();
  EXPECT_EQ(v[0], 2.0f);
  EXPECT_EQ(v[511], 2.0f);
}

TEST_F(RecorderTest, FillCopyAndKernelsOrderCorrectly) {
  Tensor a = Tensor::empty(ctx(), {1000}, DType::f32, "a");
  Tensor b = Tensor::empty(ctx(), {1000}, DType::f32, "b");
  float three = 3.0f;
  uint32_t bits;
  std::memcpy(&bits, &three, 4);
  vk::Recorder rec(ctx());
  rec.begin();
  rec.fill(a, bits);
  rec.copy(a, b);
  ops::axpy(rec, 1.0f, a, b);  // b = 6
  rec.copy(b, a);              // a = 6
  rec.end();
  rec.run();
  EXPECT_EQ(a.download<float>()[999], 6.0f);
  EXPECT_EQ(b.download<float>()[0], 6.0f);
  rec.begin();
  EXPECT_THROW(rec.copy(a, a.slice(0, 10)), Error) << "size mismatch";
  EXPECT_THROW(rec.copy(a.slice(0, 10), a.slice(5, 15)), Error) << "overlap";
  rec.end();
}

TEST_F(RecorderTest, RecorderMisuseIsAnError) {
  vk::Recorder rec(ctx());
  EXPECT_THROW(rec.submit(), Error);
  Tensor x = Tensor::empty(ctx(), {4}, DType::f32, "x");
  EXPECT_THROW(ops::axpy(rec, 1.0f, x, x), Error) << "dispatch outside begin()";
  rec.begin();
  Tensor odd = Tensor::empty(ctx(), {8}, DType::f32, "odd").view(1, {4});  // 4-byte offset
  EXPECT_THROW(ops::axpy(rec, 1.0f, x, odd), Error) << "misaligned binding";
  rec.end();
}

TEST_F(RecorderTest, TimestampsAreSane) {
  const int64_t n = 1 << 20;
  Tensor x = Tensor::from<float>(ctx(), random_floats(n, 3), {n}, "x");
  Tensor y = Tensor::from<float>(ctx(), random_floats(n, 4), {n}, "y");
  vk::RecorderOptions opt;
  opt.timing = vk::Timing::PerOp;
  opt.name = "timed";
  vk::Recorder rec(ctx(), opt);
  rec.begin();
  for (int i = 0; i < 10; ++i) ops::axpy(rec, 0.5f, x, y);
  rec.end();
  rec.run();  // warm-up (first dispatch compiles on lavapipe)
  const auto t0 = std::chrono::steady_clock::now();
  rec.run();
  const double wall_ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(rec.timings().size(), 10u);
  double sum = 0;
  for (const auto& t : rec.timings()) {
    EXPECT_EQ(t.label, "axpy");
    EXPECT_GT(t.gpu_ns, 0.0);
    sum += t.gpu_ns;
  }
  EXPECT_GT(rec.gpu_total_ns(), 0.0);
  EXPECT_NEAR(sum, rec.gpu_total_ns(), 1.0);
  EXPECT_LE(rec.gpu_total_ns(), wall_ns * 1.05 + 1e5) << "GPU time cannot exceed the wall time around it";
  // 10 x 12 MB of traffic takes at least 10 us on any device of today.
  EXPECT_GT(rec.gpu_total_ns(), 1e4);
  EXPECT_EQ(rec.timing_overflow(), 0u);
}

TEST_F(RecorderTest, TotalTimingBracketsTheSubmission) {
  const int64_t n = 1 << 20;
  Tensor x = Tensor::from<float>(ctx(), random_floats(n, 3), {n}, "x");
  Tensor y = Tensor::from<float>(ctx(), random_floats(n, 4), {n}, "y");
  vk::RecorderOptions opt;
  opt.timing = vk::Timing::Total;
  vk::Recorder rec(ctx(), opt);
  rec.begin();
  for (int i = 0; i < 4; ++i) ops::axpy(rec, 0.5f, x, y);
  rec.end();
  rec.run();
  const auto t0 = std::chrono::steady_clock::now();
  rec.run();
  const double wall_ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(rec.timings().empty());
  EXPECT_GT(rec.gpu_total_ns(), 4e3);
  EXPECT_LE(rec.gpu_total_ns(), wall_ns * 1.05 + 1e5);
}

TEST_F(RecorderTest, TimingCapacityOverflowIsCounted) {
  Tensor x = Tensor::empty(ctx(), {64}, DType::f32, "x");
  Tensor y = Tensor::empty(ctx(), {64}, DType::f32, "y");
  vk::RecorderOptions opt;
  opt.timing = vk::Timing::PerOp;
  opt.max_timed_ops = 3;
  vk::Recorder rec(ctx(), opt);
  rec.begin();
  for (int i = 0; i < 5; ++i) ops::axpy(rec, 1.0f, x, y);
  rec.end();
  rec.run();
  EXPECT_EQ(rec.timings().size(), 3u);
  EXPECT_EQ(rec.timing_overflow(), 2u);
}

TEST_F(RecorderTest, LongGridsFoldIntoTwoDimensions) {
  const vk::Groups g = vk::groups_1d(ctx(), 70000);
  EXPECT_LE(g.x, ctx().caps().max_workgroup_count[0]);
  EXPECT_GE(g.total(), 70000u);
  const int64_t n = 70000 * 64 - 5;  // iota: 64 elements per group -> 70000 groups
  Tensor t = Tensor::empty(ctx(), {n}, DType::u32, "iota");
  t.fill(0xffffffffu);
  vk::Recorder rec(ctx());
  rec.begin();
  ops::iota(rec, t, 7);
  rec.end();
  rec.run();
  auto v = t.download<uint32_t>();
  for (int64_t i = 0; i < n; ++i) ASSERT_EQ(v[i], uint32_t(i + 7)) << i;
}

}  // namespace
}  // namespace auface::test
