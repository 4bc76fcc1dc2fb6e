#pragma once
// The Vulkan runtime: instance (+ validation), device choice, logical device with the
// features the kernels need, one compute queue, pipeline cache, kernels, allocation stats.
//
// Environment variables (each has a ContextOptions field that overrides it):
//   AUFACE_DEVICE           device index (as `auface devices` lists it) or a case-insensitive
//                           part of its name; default: discrete > integrated > virtual > CPU
//   AUFACE_VALIDATION       1: enable the Khronos validation layer and collect its messages
//   AUFACE_PIPELINE_CACHE   directory for the pipeline cache, or "off";
//                           default $XDG_CACHE_HOME/auface or ~/.cache/auface
//   AUFACE_VULKAN_LIBRARY   path of the Vulkan loader to open (default libvulkan.so.1)
//   AUFACE_KERNEL_VARIANT   auto (default), gpu or cpu: which build of the kernels that have two
//
// Kernel variants: a shader marked `// auface-variant: cpu` (the GEMM-core includers: sgemm,
// sgemm_strided, conv_*) is also built for CPU devices, whose compilers (llvmpipe) run each
// invocation group as one SIMD vector and make every memory access a per-lane loop
// (shaders/gemm_core.glsl). `auto` picks the cpu build on a CPU device with 8-wide subgroups
// and subgroup broadcasts, the gpu build elsewhere; kernel(name) then resolves to "name@cpu".
// Both builds compute the same sums in the same order of depth, not the same bits.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "vk/api.h"
#include "vk/capabilities.h"
#include "vk/instance.h"

namespace auface::vk {

class Buffer;
class Kernel;
struct SpecConstants;

struct ContextOptions {
  std::optional<bool> validation;                 // unset: AUFACE_VALIDATION
  std::optional<std::string> device;              // unset: AUFACE_DEVICE
  std::optional<std::string> pipeline_cache_dir;  // unset: AUFACE_PIPELINE_CACHE / default
  // Treat device memory as not host-visible even on unified-memory devices, so the staging
  // path that discrete GPUs take is exercised (tests turn this on for coverage).
  bool force_staging = false;
  // Print validation messages to stderr as they arrive (they are always collected).
  bool print_validation = true;
  std::optional<std::string> kernel_variant;  // unset: AUFACE_KERNEL_VARIANT (auto|gpu|cpu)
};

struct AllocationStats {
  uint64_t allocations = 0;  // vkAllocateMemory calls so far
  uint64_t live_allocations = 0;
  uint64_t live_bytes = 0, peak_bytes = 0;
};

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  Instance& instance() { return *instance_; }
  const Capabilities& caps() const { return caps_; }
  VkDevice device() const { return device_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkQueue queue() const { return queue_; }
  bool force_staging() const { return options_.force_staging; }
  bool validation() const { return instance_->validation(); }
  // "cpu" when the kernels' CPU builds are used, "gpu" otherwise (see "Kernel variants").
  const std::string& kernel_variant() const { return kernel_variant_; }

  // Memory type index for a buffer's requirements: device-local first for `device_local`,
  // host-visible+coherent (cached preferred) otherwise. UINT32_MAX if none.
  uint32_t memory_type(uint32_t type_bits, bool device_local) const;
  bool memory_type_host_visible(uint32_t type) const;
  bool memory_type_coherent(uint32_t type) const;

  // Allocation bookkeeping (every vkAllocateMemory of auface goes through here).
  VkDeviceMemory allocate(const VkMemoryAllocateInfo& info, const std::string& what);
  void free(VkDeviceMemory memory, uint64_t bytes);
  AllocationStats allocation_stats() const;

  // The kernel named like its shader file (shaders/<name>.comp), compiled once and cached.
  const Kernel& kernel(const std::string& name);
  const Kernel& kernel(const std::string& name, const SpecConstants& spec);
  VkPipelineCache pipeline_cache() const { return pipeline_cache_; }

  // Copies between host memory and a device buffer through one reusable staging buffer
  // (grown on demand up to 64 MiB, larger transfers go in chunks). Blocking.
  void staged_upload(VkBuffer dst, uint64_t offset, const void* src, uint64_t bytes);
  void staged_download(VkBuffer src, uint64_t offset, void* dst, uint64_t bytes);

  // Records commands into a one-time command buffer, submits and waits (uploads, downloads).
  void run_once(const std::function<void(VkCommandBuffer)>& record, const char* what);
  std::mutex& queue_mutex() { return queue_mutex_; }

  // Names a Vulkan object for validation messages and debuggers (no-op without debug utils).
  void set_name(VkObjectType type, uint64_t handle, const std::string& name) const;

 private:
  void create_device();
  void choose_kernel_variant(const std::string& want);  // want: auto (or empty), gpu, cpu
  void release();                                       // destroys what create_device made (the destructor; idempotent)
  void load_pipeline_cache();
  void save_pipeline_cache();

  ContextOptions options_;
  std::shared_ptr<Instance> instance_;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  Capabilities caps_;
  VkPhysicalDeviceMemoryProperties mem_props_{};
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  VkCommandPool once_pool_ = VK_NULL_HANDLE;
  VkFence once_fence_ = VK_NULL_HANDLE;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  std::string pipeline_cache_file_;
  std::string kernel_variant_ = "gpu";
  std::mutex queue_mutex_, kernel_mutex_, staging_mutex_;
  std::unique_ptr<Buffer> staging_;
  std::map<std::string, std::unique_ptr<Kernel>> kernels_;
  mutable std::mutex alloc_mutex_;
  AllocationStats stats_;
};

// Reads an environment variable; empty string when unset.
std::string getenv_str(const char* name);

}  // namespace auface::vk
