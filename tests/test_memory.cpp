// Buffers, staging, arena, tensors and their checks.
#include <numeric>

#include "ops/elementwise.h"
#include "ops/reduce.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=MemoryTest.*): VkTest fails any validation message.
class MemoryTest : public VkTest {};

void round_trip(vk::Context& c) {
  auto buf = vk::Buffer::create(c, 1 << 20, vk::MemoryKind::Device, "round-trip");
  std::vector<uint8_t> data(1 << 20);
  std::mt19937 rng(7);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  buf->upload(data.data(), data.size());
  std::vector<uint8_t> back(data.size());
  buf->download(back.data(), back.size());
  EXPECT_EQ(back, data);
  // Sub-ranges at odd offsets.
  std::vector<uint8_t> part(1000, 0xab);
  buf->upload(part.data(), part.size(), 12345);
  std::vector<uint8_t> got(1002);
  buf->download(got.data(), got.size(), 12344);
  EXPECT_EQ(got.front(), data[12344]);
  EXPECT_EQ(got.back(), data[12345 + 1000]);
  EXPECT_TRUE(std::all_of(got.begin() + 1, got.end() - 1, [](uint8_t v) { return v == 0xab; }));
}

TEST_F(MemoryTest, UploadDownloadRoundTrip) {
  auto buf = vk::Buffer::create(ctx(), 64, vk::MemoryKind::Device, "probe");
  EXPECT_EQ(buf->mapped() != nullptr, ctx().caps().unified_memory) << "unified devices map device buffers";
  round_trip(ctx());
}

TEST_F(MemoryTest, UploadDownloadThroughStagingAsOnDiscreteGpus) {
  vk::ContextOptions o;
  o.validation = true;
  o.print_validation = false;
  o.force_staging = true;
  o.pipeline_cache_dir = "off";
  vk::Context c(o);
  auto buf = vk::Buffer::create(c, 64, vk::MemoryKind::Device, "probe");
  EXPECT_EQ(buf->mapped(), nullptr);
  round_trip(c);
  // A kernel on the staged path too.
  auto x = Tensor::from<float>(c, std::vector<float>{1, 2, 3}, {3}, "x");
  auto y = Tensor::from<float>(c, std::vector<float>{10, 20, 30}, {3}, "y");
  vk::Recorder rec(c);
  rec.begin();
  ops::axpy(rec, 2.0f, x, y);
  rec.end();
  rec.run();
  EXPECT_EQ(y.download<float>(), (std::vector<float>{12, 24, 36}));
  expect_no_validation_messages(c);
}

TEST_F(MemoryTest, OutOfRangeCopyIsAnErrorNotACrash) {
  auto buf = vk::Buffer::create(ctx(), 256, vk::MemoryKind::Device, "small");
  std::vector<uint8_t> data(300);
  try {
    buf->upload(data.data(), data.size());
    FAIL();
  } catch (const Error& e) { EXPECT_NE(std::string(e.what()).find("'small'"), std::string::npos) << e.what(); }
  EXPECT_THROW(buf->download(data.data(), 10, 250), Error);
}

TEST_F(MemoryTest, ArenaAlignsDoesNotOverlapAndReleasesToMark) {
  vk::Arena arena(ctx(), 1 << 16, "arena");
  const uint64_t align = std::max<uint64_t>(16, ctx().caps().min_storage_buffer_offset_alignment);
  auto a = arena.allocate(10, "a");
  auto b = arena.allocate(100, "b");
  EXPECT_EQ(a.offset % align, 0u);
  EXPECT_EQ(b.offset % align, 0u);
  EXPECT_GE(b.offset, a.offset + a.size);
  const uint64_t m = arena.mark();
  auto c = arena.allocate(1000, "c", 256);
  EXPECT_EQ(c.offset % 256, 0u);
  arena.release(m);
  auto d = arena.allocate(1000, "d", 256);
  EXPECT_EQ(d.offset, c.offset) << "released space is reused";
  EXPECT_GE(arena.peak(), d.offset + d.size);
}

TEST_F(MemoryTest, ArenaFullErrorSaysHowMuchIsNeeded) {
  vk::Arena arena(ctx(), 4096, "tiny-arena");
  arena.allocate(4000, "first");
  try {
    arena.allocate(1000, "activations");
    FAIL();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("tiny-arena"), std::string::npos) << msg;
    EXPECT_NE(msg.find("activations"), std::string::npos) << msg;
    EXPECT_NE(msg.find("at least"), std::string::npos) << msg;
  }
}

TEST_F(MemoryTest, RepeatedStepsAllocateNoDeviceMemory) {
  vk::Arena arena(ctx(), 1 << 20, "step-arena");
  Tensor x = Tensor::empty(arena, {4096}, DType::f32, "x");
  Tensor y = Tensor::empty(arena, {4096}, DType::f32, "y");
  Tensor s = Tensor::empty(arena, {ops::sum_scratch_elements(4096)}, DType::f32, "scratch");
  Tensor out = Tensor::empty(arena, {1}, DType::f32, "out");
  x.fill(1.0f);
  y.fill(0.0f);
  vk::Recorder rec(ctx());
  rec.begin();
  ops::axpy(rec, 1.0f, x, y);
  ops::sum(rec, y, out, s);
  rec.end();
  rec.run();  // first submission may create pipelines
  const auto before = ctx().allocation_stats();
  for (int step = 0; step < 5; ++step) {
    y.fill(0.0f);
    rec.run();
  }
  EXPECT_EQ(ctx().allocation_stats().allocations, before.allocations);
  EXPECT_EQ(out.download<float>()[0], 4096.0f);
}

TEST_F(MemoryTest, TensorViewsShareStorage) {
  std::vector<float> v(24);
  std::iota(v.begin(), v.end(), 0.0f);
  Tensor t = Tensor::from<float>(ctx(), v, {4, 6}, "t");
  EXPECT_EQ(t.numel(), 24);
  EXPECT_EQ(t.nbytes(), 96u);
  EXPECT_EQ(t.dim(-1), 6);
  Tensor rows = t.slice(1, 3);
  EXPECT_EQ(rows.shape(), (Shape{2, 6}));
  EXPECT_EQ(rows.download<float>().front(), 6.0f);
  EXPECT_EQ(rows.download<float>().back(), 17.0f);
  rows.fill(-1.0f);
  auto all = t.download<float>();
  EXPECT_EQ(all[5], 5.0f);
  EXPECT_EQ(all[6], -1.0f);
  EXPECT_EQ(all[17], -1.0f);
  EXPECT_EQ(all[18], 18.0f);
  EXPECT_EQ(t.reshape({-1, 3}).shape(), (Shape{8, 3}));
  Tensor mid = t.view(20, {4});
  EXPECT_EQ(mid.download<float>(), (std::vector<float>{20, 21, 22, 23}));
}

TEST_F(MemoryTest, TensorChecksHaveClearMessages) {
  Tensor t = Tensor::empty(ctx(), {8, 3}, DType::f32, "beta");
  try {
    t.expect({8, 4}, DType::f32);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'beta'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("f32[8, 4]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("f32[8, 3]"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(t.expect({-1, 3}, DType::f32));
  EXPECT_THROW(t.expect({8, 3}, DType::i32), InputError);
  EXPECT_THROW(t.upload(std::vector<float>(23)), Error);
  EXPECT_THROW(t.upload(std::vector<int32_t>(24)), Error);
  EXPECT_THROW(t.slice(2, 9), Error);
  EXPECT_THROW(t.reshape({5, 5}), Error);
  EXPECT_THROW(t.view(20, {5}), Error);
  EXPECT_THROW(t.dim(2), Error);
  Tensor ints = Tensor::from<int32_t>(ctx(), std::vector<int32_t>{-3, 7}, {2}, "ints");
  EXPECT_EQ(ints.download<int32_t>(), (std::vector<int32_t>{-3, 7}));
}

}  // namespace
}  // namespace auface::test
