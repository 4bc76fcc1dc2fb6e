// Instance, device choice, capability table, validation layer.
#include <cstring>

#include "ops/elementwise.h"
#include "vk/result.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=ContextTest.*): VkTest fails any validation message.
class ContextTest : public VkTest {};

TEST_F(ContextTest, CapabilityTableIsFilled) {
  const vk::Capabilities& c = ctx().caps();
  EXPECT_FALSE(c.name.empty());
  EXPECT_GE(c.api_version, VK_API_VERSION_1_2);
  EXPECT_GE(c.subgroup_size, 1u);
  EXPECT_EQ(c.subgroup_size & (c.subgroup_size - 1), 0u) << "subgroup size must be a power of two";
  EXPECT_LE(c.min_subgroup_size, c.subgroup_size);
  EXPECT_GE(c.max_subgroup_size, c.subgroup_size);
  EXPECT_GE(c.max_shared_memory, 16384u);  // Vulkan minimum
  EXPECT_GE(c.max_push_constants, 128u);
  EXPECT_GE(c.max_workgroup_invocations, 128u);
  EXPECT_GE(c.max_workgroup_count[0], 65535u);
  EXPECT_GE(c.max_storage_buffer_range, 1u << 27);
  EXPECT_GT(c.min_storage_buffer_offset_alignment, 0u);
  EXPECT_NE(c.compute_queue_family, UINT32_MAX);
  EXPECT_TRUE(c.timestamps);
  EXPECT_GT(c.timestamp_period_ns, 0.0);
  EXPECT_TRUE(c.subgroup_basic);
}

TEST_F(ContextTest, LavapipeFactsFromLavapipeMd) {
  const vk::Capabilities& c = ctx().caps();
  if (c.driver_name != "llvmpipe") GTEST_SKIP() << "not lavapipe: " << c.name;
  EXPECT_EQ(c.type, "cpu");
  EXPECT_EQ(c.max_shared_memory, 32768u);
  EXPECT_EQ(c.max_push_constants, 128u);
  EXPECT_EQ(c.max_storage_buffer_range, 128ull << 20);
  EXPECT_TRUE(c.unified_memory);
  EXPECT_TRUE(c.buffer_int64_atomics);
  EXPECT_TRUE(c.buffer_float32_atomic_add);
  EXPECT_TRUE(c.push_descriptors);
  EXPECT_FALSE(c.subgroup_clustered);
}

TEST_F(ContextTest, KernelVariantFollowsTheDeviceClass) {
  // auto: the cpu build on a CPU device with 8-wide subgroups (lavapipe on AVX2), else gpu.
  const auto& caps = ctx().caps();
  const bool cpu = caps.type == "cpu" && caps.subgroup_size == 8 && caps.subgroup_ballot;
  EXPECT_EQ(ctx().kernel_variant(), cpu ? "cpu" : "gpu");
  EXPECT_EQ(ctx().kernel("conv_fwd").name(), cpu ? "conv_fwd@cpu" : "conv_fwd");
  // The builds differ in shape, not only in name: 64 invocations with 8 x 8 blocks vs 256.
  EXPECT_EQ(ctx().kernel("conv_fwd").invocations_per_group(), cpu ? 64u : 256u);
  EXPECT_EQ(gpu_variant_context().kernel("conv_fwd").invocations_per_group(), 256u);
  EXPECT_EQ(ctx().kernel("axpy").name(), "axpy");  // one build only
  EXPECT_EQ(gpu_variant_context().kernel_variant(), "gpu");
  EXPECT_EQ(gpu_variant_context().kernel("sgemm").name(), "sgemm");
  vk::ContextOptions o;
  o.pipeline_cache_dir = "off";
  o.kernel_variant = "fast";
  try {
    vk::Context bad(o);
    ADD_FAILURE() << "an unknown kernel variant was accepted";
  } catch (const InputError& e) {  // bad usage: exit status 2 in the CLI
    EXPECT_NE(std::string(e.what()).find("not one of auto, gpu, cpu"), std::string::npos) << e.what();
  }
}

TEST_F(ContextTest, UnknownDeviceNameListsTheDevices) {
  vk::ContextOptions o;
  o.validation = true;
  o.device = "no-such-gpu-9000";
  try {
    vk::Context c(o);
    FAIL() << "expected NoVulkan";
  } catch (const vk::NoVulkan& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no-such-gpu-9000"), std::string::npos) << msg;
    EXPECT_NE(msg.find(ctx().caps().name), std::string::npos) << "message should list the devices: " << msg;
    EXPECT_NE(msg.find("AUFACE_DEVICE"), std::string::npos) << msg;
  }
}

TEST_F(ContextTest, DeviceIndexOutOfRangeIsRejected) {
  vk::Instance inst(false);
  EXPECT_THROW(inst.choose("99"), vk::NoVulkan);
  EXPECT_EQ(inst.choose("0"), 0u);
  EXPECT_EQ(inst.choose(""), inst.choose(std::to_string(inst.choose(""))));
}

TEST_F(ContextTest, DeviceChosenByPartOfNameCaseInsensitive) {
  vk::Instance inst(false);
  const std::string name = inst.devices().at(0).name;
  std::string part = name.substr(0, std::min<size_t>(4, name.size()));
  for (auto& ch : part) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  EXPECT_EQ(inst.devices().at(inst.choose(part)).name.substr(0, 4), name.substr(0, 4));
}

// The check that every other test's "no validation message" assertion can fail: a call that
// breaks a valid-usage rule must produce a message.
TEST_F(ContextTest, ValidationLayerCatchesAnInvalidCall) {
  ASSERT_TRUE(ctx().validation());
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = 64;
  bi.usage = 0;  // VUID-VkBufferCreateInfo-usage-requiredbitmask
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkBuffer b = VK_NULL_HANDLE;
  vk::vkCreateBuffer(ctx().device(), &bi, nullptr, &b);
  if (b) vk::vkDestroyBuffer(ctx().device(), b, nullptr);
  auto msgs = ctx().instance().take_messages();
  ASSERT_FALSE(msgs.empty()) << "the validation layer did not report a buffer with no usage flags";
  bool found = false;
  for (auto& m : msgs) found = found || m.id.find("VkBufferCreateInfo-usage") != std::string::npos;
  EXPECT_TRUE(found) << msgs[0].id << ": " << msgs[0].text;
}

// And the same for synchronization: without the recorder's barrier, a read-after-write
// hazard between two dispatches is reported (so the barrier tests above mean something).
TEST_F(ContextTest, SynchronizationValidationCatchesAMissingBarrier) {
  Tensor x = Tensor::empty(ctx(), {256}, DType::f32, "x");
  Tensor y = Tensor::empty(ctx(), {256}, DType::f32, "y");
  Tensor z = Tensor::empty(ctx(), {256}, DType::f32, "z");
  vk::RecorderOptions opt;
  opt.auto_barriers = false;
  vk::Recorder rec(ctx(), opt);
  rec.begin();
  ops::axpy(rec, 1.0f, x, y);  // writes y
  ops::axpy(rec, 1.0f, y, z);  // reads y: needs a barrier
  rec.end();
  rec.run();
  auto msgs = ctx().instance().take_messages();
  bool hazard = false;
  for (auto& m : msgs) hazard = hazard || m.id.find("SYNC-HAZARD") != std::string::npos;
  EXPECT_TRUE(hazard) << "synchronization validation is not active (" << msgs.size() << " messages)";
}

TEST_F(ContextTest, ResultErrorsNameTheOperation) {
  try {
    vk::check(VK_ERROR_DEVICE_LOST, "vkQueueSubmit (step)");
    FAIL();
  } catch (const vk::DeviceLost& e) {
    EXPECT_NE(std::string(e.what()).find("vkQueueSubmit (step)"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("VK_ERROR_DEVICE_LOST"), std::string::npos);
  }
  try {
    vk::check(VK_ERROR_OUT_OF_DEVICE_MEMORY, "vkAllocateMemory (activations)", 3ull << 30);
    FAIL();
  } catch (const vk::OutOfMemory& e) {
    EXPECT_EQ(e.requested_bytes(), 3ull << 30);
    EXPECT_NE(std::string(e.what()).find("3.00 GiB"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("activations"), std::string::npos);
  }
}

TEST_F(ContextTest, HugeAllocationGivesOutOfMemoryNotACrash) {
  const uint64_t too_big = ctx().caps().max_memory_allocation + (1ull << 20);
  EXPECT_THROW(vk::Buffer(ctx(), too_big, vk::MemoryKind::Device, "too-big"), vk::OutOfMemory);
}

}  // namespace
}  // namespace auface::test
