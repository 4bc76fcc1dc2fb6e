// SPIR-V reflection of the embedded kernels drives layouts, checks and barriers.
#include "vk/reflect.h"
#include "vk/spirv_registry.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=ReflectTest.*): VkTest fails any validation message.
class ReflectTest : public VkTest {};

TEST(Reflect, AxpyBindingsAccessAndPushSize) {
  const auto L = vk::reflect_spirv(vk::find_spirv("axpy"), "axpy");
  ASSERT_EQ(L.bindings.size(), 2u);
  EXPECT_TRUE(L.bindings[0].readonly);
  EXPECT_FALSE(L.bindings[0].writeonly);
  EXPECT_FALSE(L.bindings[1].readonly);
  EXPECT_FALSE(L.bindings[1].writeonly);
  EXPECT_EQ(L.push_constant_bytes, 8u);
  EXPECT_EQ(L.local_size, (std::array<uint32_t, 3>{256, 1, 1}));
}

TEST(Reflect, WriteOnlyAndMatrixKernels) {
  const auto copy = vk::reflect_spirv(vk::find_spirv("copy_vec4"), "copy_vec4");
  ASSERT_EQ(copy.bindings.size(), 2u);
  EXPECT_TRUE(copy.bindings[1].writeonly);
  const auto gemm = vk::reflect_spirv(vk::find_spirv("sgemm"), "sgemm");
  EXPECT_EQ(gemm.bindings.size(), 3u);
  EXPECT_EQ(gemm.push_constant_bytes, 32u);
  const auto empty = vk::reflect_spirv(vk::find_spirv("empty"), "empty");
  EXPECT_TRUE(empty.bindings.empty());
  EXPECT_EQ(empty.push_constant_bytes, 0u);
  EXPECT_EQ(empty.local_size[0], 64u);
}

TEST(Reflect, EveryEmbeddedKernelReflects) {
  ASSERT_FALSE(vk::spirv_registry().empty());
  for (const auto& blob : vk::spirv_registry()) {
    const auto L = vk::reflect_spirv({blob.words, blob.word_count}, blob.name);
    EXPECT_LE(L.push_constant_bytes, 128u) << blob.name << ": lavapipe allows 128 bytes of push constants";
    EXPECT_GE(L.local_size[0] * L.local_size[1] * L.local_size[2], 32u)
        << blob.name << ": tiny workgroups are slow on lavapipe";
  }
}

TEST(Reflect, MalformedModulesAreRejectedWithTheKernelName) {
  std::vector<uint32_t> junk = {0xdeadbeef, 0, 0, 0, 0};
  try {
    vk::reflect_spirv(junk, "junk");
    FAIL();
  } catch (const Error& e) { EXPECT_NE(std::string(e.what()).find("junk"), std::string::npos); }
  auto words = vk::find_spirv("axpy");
  std::vector<uint32_t> truncated(words.begin(), words.end());
  truncated.push_back((5u << 16) | 71u);  // an OpDecorate claiming 4 operands that are not there
  EXPECT_THROW(vk::reflect_spirv(truncated, "truncated"), Error);
}

TEST_F(ReflectTest, UnknownKernelListsTheKnownOnes) {
  try {
    ctx().kernel("no_such_kernel");
    FAIL();
  } catch (const Error& e) { EXPECT_NE(std::string(e.what()).find("axpy"), std::string::npos) << e.what(); }
}

TEST_F(ReflectTest, PushConstantMirrorMismatchIsCaught) {
  Tensor x = Tensor::empty(ctx(), {16}, DType::f32, "x");
  Tensor y = Tensor::empty(ctx(), {16}, DType::f32, "y");
  vk::Recorder rec(ctx());
  rec.begin();
  struct Wrong {
    uint32_t n;
  };
  try {
    rec.dispatch(ctx().kernel("axpy"), {x, y}, Wrong{16}, vk::Groups{1, 1, 1});
    FAIL();
  } catch (const Error& e) { EXPECT_NE(std::string(e.what()).find("push-constant"), std::string::npos) << e.what(); }
  EXPECT_THROW(rec.dispatch(ctx().kernel("axpy"), {x}, Wrong{16}, vk::Groups{1, 1, 1}), Error);
  rec.end();
}

}  // namespace
}  // namespace auface::test
