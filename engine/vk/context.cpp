#include "vk/context.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "vk/buffer.h"
#include "vk/instance_internal.h"
#include "vk/kernel.h"
#include "vk/result.h"
#include "vk/spirv_registry.h"

namespace auface::vk {

namespace fs = std::filesystem;

static bool env_flag(const char* name) {
  const std::string v = getenv_str(name);
  return !v.empty() && v != "0" && v != "off" && v != "false" && v != "no";
}

Context::Context(const ContextOptions& options) : options_(options) {
  // An unknown variant is refused before any Vulkan object exists (nothing to release).
  const std::string variant = options.kernel_variant.value_or(getenv_str("AUFACE_KERNEL_VARIANT"));
  if (!variant.empty() && variant != "auto" && variant != "gpu" && variant != "cpu")
    throw InputError("AUFACE_KERNEL_VARIANT / kernel variant '" + variant + "' is not one of auto, gpu, cpu");
  const bool validation = options.validation.value_or(env_flag("AUFACE_VALIDATION"));
  instance_ = std::make_shared<Instance>(validation, options.print_validation);
  const uint32_t index = instance_->choose(options.device.value_or(getenv_str("AUFACE_DEVICE")));
  physical_ = instance_->physical_devices()[index];
  create_device();
  try {
    choose_kernel_variant(variant);
  } catch (...) {
    release();  // a throwing constructor runs no destructor
    throw;
  }
  load_pipeline_cache();
}

void Context::choose_kernel_variant(const std::string& want) {
  // The cpu build's subgroup s owns rows 8 s .. 8 s + 7 and broadcasts within 8 lanes.
  const bool cpu_ok = caps_.subgroup_size == 8 && caps_.subgroup_basic && caps_.subgroup_ballot &&
                      (!caps_.subgroup_size_control || (caps_.min_subgroup_size == 8 && caps_.max_subgroup_size == 8));
  if (want.empty() || want == "auto")
    kernel_variant_ = caps_.type == "cpu" && cpu_ok ? "cpu" : "gpu";
  else if (want == "gpu")
    kernel_variant_ = "gpu";
  else {  // "cpu" (the constructor refused anything else)
    if (!cpu_ok)
      throw InputError("kernel variant 'cpu' needs 8-wide subgroups with broadcast; " + caps_.name + " has " +
                       std::to_string(caps_.subgroup_size) + "-wide subgroups (use AUFACE_KERNEL_VARIANT=auto or gpu)");
    kernel_variant_ = "cpu";
  }
}

Context::~Context() { release(); }

void Context::release() {
  if (!device_) return;
  vkDeviceWaitIdle(device_);
  kernels_.clear();
  staging_.reset();
  save_pipeline_cache();
  if (pipeline_cache_) vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
  if (once_fence_) vkDestroyFence(device_, once_fence_, nullptr);
  if (once_pool_) vkDestroyCommandPool(device_, once_pool_, nullptr);
  vkDestroyDevice(device_, nullptr);
  device_ = VK_NULL_HANDLE;
}

void Context::create_device() {
  DeviceQuery q =
      query_device(physical_, static_cast<uint32_t>(std::find(instance_->physical_devices().begin(),
                                                              instance_->physical_devices().end(), physical_) -
                                                    instance_->physical_devices().begin()));
  const Capabilities& sup = q.caps;
  caps_ = sup;
  vkGetPhysicalDeviceMemoryProperties(physical_, &mem_props_);
  const bool v13 = sup.api_version >= VK_API_VERSION_1_3;

  // Enable what the kernels may use, where supported; the capability table records it so
  // kernels that need a feature can refuse with a clear message on devices without it.
  VkPhysicalDeviceFeatures2 f{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f.features.shaderFloat64 = sup.float64;
  f.features.shaderInt64 = sup.int64;
  f.features.shaderInt16 = sup.int16;
  VkPhysicalDeviceVulkan11Features f11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
  f11.storageBuffer16BitAccess = sup.storage_buffer_16bit;
  VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  f12.shaderBufferInt64Atomics = sup.buffer_int64_atomics;
  f12.shaderSharedInt64Atomics = sup.shared_int64_atomics;
  f12.shaderFloat16 = sup.float16;
  f12.shaderInt8 = sup.int8;
  f12.storageBuffer8BitAccess = sup.storage_buffer_8bit;
  f12.hostQueryReset = sup.host_query_reset;
  VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  f13.subgroupSizeControl = sup.subgroup_size_control;
  f13.computeFullSubgroups = sup.subgroup_size_control;
  VkPhysicalDeviceSubgroupSizeControlFeatures fsc{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES};
  fsc.subgroupSizeControl = sup.subgroup_size_control;
  VkPhysicalDeviceShaderAtomicFloatFeaturesEXT fa{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_FEATURES_EXT};
  fa.shaderBufferFloat32Atomics = sup.buffer_float32_atomic_add;
  fa.shaderBufferFloat32AtomicAdd = sup.buffer_float32_atomic_add;
  fa.shaderSharedFloat32Atomics = sup.shared_float32_atomic_add;
  fa.shaderSharedFloat32AtomicAdd = sup.shared_float32_atomic_add;
  VkPhysicalDeviceShaderAtomicFloat2FeaturesEXT fa2{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_2_FEATURES_EXT};
  fa2.shaderBufferFloat32AtomicMinMax = sup.buffer_float32_atomic_min_max;

  std::vector<const char*> extensions;
  void** tail = &f.pNext;
  auto link = [&](auto& s) {
    *tail = &s;
    tail = &s.pNext;
  };
  link(f11);
  link(f12);
  if (v13)
    link(f13);
  else if (sup.subgroup_size_control) {
    link(fsc);
    extensions.push_back(VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  }
  if (q.has_extension(VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME)) {
    link(fa);
    extensions.push_back(VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME);
  }
  if (q.has_extension(VK_EXT_SHADER_ATOMIC_FLOAT_2_EXTENSION_NAME)) {
    link(fa2);
    extensions.push_back(VK_EXT_SHADER_ATOMIC_FLOAT_2_EXTENSION_NAME);
  }
  if (sup.push_descriptors) extensions.push_back(VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME);
  if (q.has_extension("VK_KHR_portability_subset")) extensions.push_back("VK_KHR_portability_subset");

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = sup.compute_queue_family;
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.pNext = &f;
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  di.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  di.ppEnabledExtensionNames = extensions.data();
  check(vkCreateDevice(physical_, &di, nullptr, &device_), "vkCreateDevice (" + sup.name + ")");
  vkGetDeviceQueue(device_, sup.compute_queue_family, 0, &queue_);

  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT | VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pi.queueFamilyIndex = sup.compute_queue_family;
  check(vkCreateCommandPool(device_, &pi, nullptr, &once_pool_), "vkCreateCommandPool");
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  check(vkCreateFence(device_, &fi, nullptr, &once_fence_), "vkCreateFence");
}

uint32_t Context::memory_type(uint32_t type_bits, bool device_local) const {
  auto flags = [&](uint32_t t) { return mem_props_.memoryTypes[t].propertyFlags; };
  auto pick = [&](VkMemoryPropertyFlags want, VkMemoryPropertyFlags avoid) -> uint32_t {
    for (uint32_t t = 0; t < mem_props_.memoryTypeCount; ++t)
      if ((type_bits & (1u << t)) && (flags(t) & want) == want && !(flags(t) & avoid)) return t;
    return UINT32_MAX;
  };
  constexpr auto DL = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, HV = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
                 HC = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, CA = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
  uint32_t t = UINT32_MAX;
  if (device_local) {
    if (caps_.unified_memory) t = pick(DL | HV | HC, 0);
    if (t == UINT32_MAX) t = pick(DL, HV);  // plain VRAM on discrete GPUs (not the BAR window)
    if (t == UINT32_MAX) t = pick(DL, 0);
    if (t == UINT32_MAX) t = pick(0, 0);
  } else {
    t = pick(HV | HC | CA, 0);
    if (t == UINT32_MAX) t = pick(HV | HC, 0);
    if (t == UINT32_MAX) t = pick(HV, 0);
  }
  return t;
}

bool Context::memory_type_host_visible(uint32_t type) const {
  return mem_props_.memoryTypes[type].propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
}
bool Context::memory_type_coherent(uint32_t type) const {
  return mem_props_.memoryTypes[type].propertyFlags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
}

VkDeviceMemory Context::allocate(const VkMemoryAllocateInfo& info, const std::string& what) {
  VkDeviceMemory m = VK_NULL_HANDLE;
  check(vkAllocateMemory(device_, &info, nullptr, &m), "vkAllocateMemory (" + what + ")", info.allocationSize);
  std::lock_guard lock(alloc_mutex_);
  ++stats_.allocations;
  ++stats_.live_allocations;
  stats_.live_bytes += info.allocationSize;
  stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.live_bytes);
  return m;
}

void Context::free(VkDeviceMemory memory, uint64_t bytes) {
  vkFreeMemory(device_, memory, nullptr);
  std::lock_guard lock(alloc_mutex_);
  --stats_.live_allocations;
  stats_.live_bytes -= bytes;
}

AllocationStats Context::allocation_stats() const {
  std::lock_guard lock(alloc_mutex_);
  return stats_;
}

const Kernel& Context::kernel(const std::string& name) { return kernel(name, SpecConstants{}); }

const Kernel& Context::kernel(const std::string& name, const SpecConstants& spec) {
  // Keyed by the requested name: the build is resolved once, when the pipeline is made.
  const std::string key = name + spec.key();
  std::lock_guard lock(kernel_mutex_);
  auto it = kernels_.find(key);
  if (it == kernels_.end()) {
    const std::string variant = name + "@" + kernel_variant_;
    const std::string& resolved = kernel_variant_ != "gpu" && has_spirv(variant) ? variant : name;
    it = kernels_.emplace(key, std::make_unique<Kernel>(*this, resolved, spec)).first;
  }
  return *it->second;
}

void Context::run_once(const std::function<void(VkCommandBuffer)>& record, const char* what) {
  std::lock_guard lock(queue_mutex_);
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = once_pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cb = VK_NULL_HANDLE;
  check(vkAllocateCommandBuffers(device_, &ai, &cb), std::string("vkAllocateCommandBuffers (") + what + ")");
  struct Free {
    VkDevice d;
    VkCommandPool p;
    VkCommandBuffer c;
    ~Free() { vkFreeCommandBuffers(d, p, 1, &c); }
  } guard{device_, once_pool_, cb};
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cb, &bi), std::string("vkBeginCommandBuffer (") + what + ")");
  constexpr VkPipelineStageFlags work = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  VkMemoryBarrier before{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr,
                         VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT,
                         VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT};
  vkCmdPipelineBarrier(cb, work | VK_PIPELINE_STAGE_HOST_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &before, 0, nullptr,
                       0, nullptr);
  record(cb);
  VkMemoryBarrier after{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_TRANSFER_WRITE_BIT,
                        VK_ACCESS_HOST_READ_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT};
  vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT | work, 0, 1, &after, 0, nullptr,
                       0, nullptr);
  check(vkEndCommandBuffer(cb), std::string("vkEndCommandBuffer (") + what + ")");
  check(vkResetFences(device_, 1, &once_fence_), "vkResetFences");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb;
  check(vkQueueSubmit(queue_, 1, &si, once_fence_), std::string("vkQueueSubmit (") + what + ")");
  check(vkWaitForFences(device_, 1, &once_fence_, VK_TRUE, UINT64_MAX), std::string("vkWaitForFences (") + what + ")");
}

static constexpr uint64_t kStagingMax = 64ull << 20;

void Context::staged_upload(VkBuffer dst, uint64_t offset, const void* src, uint64_t bytes) {
  std::lock_guard lock(staging_mutex_);
  for (uint64_t done = 0; done < bytes;) {
    const uint64_t n = std::min(bytes - done, kStagingMax);
    if (!staging_ || staging_->size() < n)
      staging_ = std::make_unique<Buffer>(*this, std::max<uint64_t>(n, 1ull << 20), MemoryKind::Host, "staging");
    staging_->upload(static_cast<const char*>(src) + done, n, 0);
    run_once(
        [&](VkCommandBuffer cb) {
          VkBufferCopy region{0, offset + done, n};
          vkCmdCopyBuffer(cb, staging_->handle(), dst, 1, &region);
        },
        "upload");
    done += n;
  }
}

void Context::staged_download(VkBuffer src, uint64_t offset, void* dst, uint64_t bytes) {
  std::lock_guard lock(staging_mutex_);
  for (uint64_t done = 0; done < bytes;) {
    const uint64_t n = std::min(bytes - done, kStagingMax);
    if (!staging_ || staging_->size() < n)
      staging_ = std::make_unique<Buffer>(*this, std::max<uint64_t>(n, 1ull << 20), MemoryKind::Host, "staging");
    run_once(
        [&](VkCommandBuffer cb) {
          VkBufferCopy region{offset + done, 0, n};
          vkCmdCopyBuffer(cb, src, staging_->handle(), 1, &region);
        },
        "download");
    staging_->download(static_cast<char*>(dst) + done, n, 0);
    done += n;
  }
}

void Context::set_name(VkObjectType type, uint64_t handle, const std::string& name) const {
  if (!instance_->validation() || !vkSetDebugUtilsObjectNameEXT || name.empty()) return;
  VkDebugUtilsObjectNameInfoEXT ni{VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT};
  ni.objectType = type;
  ni.objectHandle = handle;
  ni.pObjectName = name.c_str();
  vkSetDebugUtilsObjectNameEXT(device_, &ni);
}

// ---- pipeline cache: one file per device (vendor, device, cache UUID), validated on load ----

static std::string cache_dir(const ContextOptions& o) {
  std::string dir = o.pipeline_cache_dir.value_or(getenv_str("AUFACE_PIPELINE_CACHE"));
  if (dir == "off" || dir == "0") return {};
  if (dir.empty()) {
    if (auto xdg = getenv_str("XDG_CACHE_HOME"); !xdg.empty())
      dir = xdg + "/auface";
    else if (auto home = getenv_str("HOME"); !home.empty())
      dir = home + "/.cache/auface";
  }
  return dir;
}

void Context::load_pipeline_cache() {
  std::vector<char> data;
  const std::string dir = cache_dir(options_);
  if (!dir.empty()) {
    char uuid[33];
    for (int i = 0; i < 16; ++i) std::snprintf(uuid + 2 * i, 3, "%02x", caps_.pipeline_cache_uuid[i]);
    char name[96];
    std::snprintf(name, sizeof name, "pipelines-%04x-%04x-%s.bin", caps_.vendor_id, caps_.device_id, uuid);
    pipeline_cache_file_ = dir + "/" + name;
    std::ifstream in(pipeline_cache_file_, std::ios::binary);
    if (in) data.assign(std::istreambuf_iterator<char>(in), {});
    // Header (VkPipelineCacheHeaderVersionOne): a cache from another driver is dropped here
    // instead of trusting every driver to reject it.
    VkPipelineCacheHeaderVersionOne h{};
    if (data.size() >= sizeof h) std::memcpy(&h, data.data(), sizeof h);
    if (data.size() < sizeof h || h.headerVersion != VK_PIPELINE_CACHE_HEADER_VERSION_ONE ||
        h.vendorID != caps_.vendor_id || h.deviceID != caps_.device_id ||
        std::memcmp(h.pipelineCacheUUID, caps_.pipeline_cache_uuid.data(), 16) != 0)
      data.clear();
  }
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = data.size();
  ci.pInitialData = data.empty() ? nullptr : data.data();
  if (vkCreatePipelineCache(device_, &ci, nullptr, &pipeline_cache_) != VK_SUCCESS) {
    ci.initialDataSize = 0;
    ci.pInitialData = nullptr;
    check(vkCreatePipelineCache(device_, &ci, nullptr, &pipeline_cache_), "vkCreatePipelineCache");
  }
}

void Context::save_pipeline_cache() {
  if (pipeline_cache_file_.empty() || !pipeline_cache_) return;
  size_t size = 0;
  if (vkGetPipelineCacheData(device_, pipeline_cache_, &size, nullptr) != VK_SUCCESS || size == 0) return;
  std::vector<char> data(size);
  if (vkGetPipelineCacheData(device_, pipeline_cache_, &size, data.data()) != VK_SUCCESS) return;
  // Best effort: a cache that cannot be written only costs compile time next run.
  std::error_code ec;
  const fs::path file(pipeline_cache_file_);
  fs::create_directories(file.parent_path(), ec);
  const fs::path tmp = file.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return;
    out.write(data.data(), static_cast<std::streamsize>(size));
    if (!out) {
      fs::remove(tmp, ec);
      return;
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) fs::remove(tmp, ec);
}

}  // namespace auface::vk
