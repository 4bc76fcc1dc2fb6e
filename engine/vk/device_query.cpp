// Reads everything auface wants to know about a physical device into a Capabilities table.
#include <algorithm>
#include <cstring>

#include "vk/instance_internal.h"

namespace auface::vk {

bool DeviceQuery::has_extension(const char* name) const {
  return std::find(extensions.begin(), extensions.end(), name) != extensions.end();
}

namespace {

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

// Builds a pNext chain: link(s) appends structure s.
class Chain {
 public:
  explicit Chain(void** head) : tail_(head) {}
  template <class S>
  void link(S& s) {
    *tail_ = &s;
    tail_ = &s.pNext;
  }

 private:
  void** tail_;
};

struct Versions {
  bool v12, v13, size_control;  // Vulkan 1.2, 1.3, subgroup size control (core or extension)
};

std::vector<std::string> query_extensions(VkPhysicalDevice pd) {
  uint32_t n = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data());
  std::vector<std::string> out;
  for (auto& e : ext) out.emplace_back(e.extensionName);
  return out;
}

// Identity, limits and subgroup properties. Only structures the device's version or
// extensions define are chained.
void query_properties(VkPhysicalDevice pd, const Versions& v, Capabilities& c) {
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  VkPhysicalDeviceVulkan11Properties p11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_PROPERTIES};
  VkPhysicalDeviceVulkan12Properties p12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlProperties psc{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES};
  Chain chain(&props.pNext);
  if (v.v12) {
    chain.link(p11);
    chain.link(p12);
  }
  if (v.size_control) chain.link(psc);
  vkGetPhysicalDeviceProperties2(pd, &props);
  const VkPhysicalDeviceLimits& L = props.properties.limits;

  c.name = props.properties.deviceName;
  c.type = type_name(props.properties.deviceType);
  c.vendor_id = props.properties.vendorID;
  c.device_id = props.properties.deviceID;
  c.driver_version = props.properties.driverVersion;
  std::memcpy(c.pipeline_cache_uuid.data(), props.properties.pipelineCacheUUID, 16);
  if (v.v12) {
    c.driver_name = p12.driverName;
    c.driver_info = p12.driverInfo;
  }
  c.max_workgroup_invocations = L.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    c.max_workgroup_size[i] = L.maxComputeWorkGroupSize[i];
    c.max_workgroup_count[i] = L.maxComputeWorkGroupCount[i];
  }
  c.max_shared_memory = L.maxComputeSharedMemorySize;
  c.max_push_constants = L.maxPushConstantsSize;
  c.max_storage_buffer_range = L.maxStorageBufferRange;
  c.min_storage_buffer_offset_alignment = L.minStorageBufferOffsetAlignment;
  c.non_coherent_atom = L.nonCoherentAtomSize;
  c.timestamp_period_ns = L.timestampPeriod;
  if (v.v12) {
    c.max_memory_allocation = p11.maxMemoryAllocationSize;
    c.subgroup_size = p11.subgroupSize;
    const bool compute_stage = p11.subgroupSupportedStages & VK_SHADER_STAGE_COMPUTE_BIT;
    const VkSubgroupFeatureFlags ops = compute_stage ? p11.subgroupSupportedOperations : 0;
    c.subgroup_basic = ops & VK_SUBGROUP_FEATURE_BASIC_BIT;
    c.subgroup_vote = ops & VK_SUBGROUP_FEATURE_VOTE_BIT;
    c.subgroup_arithmetic = ops & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
    c.subgroup_ballot = ops & VK_SUBGROUP_FEATURE_BALLOT_BIT;
    c.subgroup_shuffle = ops & VK_SUBGROUP_FEATURE_SHUFFLE_BIT;
    c.subgroup_shuffle_relative = ops & VK_SUBGROUP_FEATURE_SHUFFLE_RELATIVE_BIT;
    c.subgroup_clustered = ops & VK_SUBGROUP_FEATURE_CLUSTERED_BIT;
    c.subgroup_quad = ops & VK_SUBGROUP_FEATURE_QUAD_BIT;
  }
  c.min_subgroup_size = c.max_subgroup_size = c.subgroup_size;
  if (v.size_control) {
    c.min_subgroup_size = psc.minSubgroupSize;
    c.max_subgroup_size = psc.maxSubgroupSize;
  }
}

// The supported features (what a logical device could enable).
void query_features(VkPhysicalDevice pd, const Versions& v, const DeviceQuery& q, Capabilities& c) {
  VkPhysicalDeviceFeatures2 f{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  VkPhysicalDeviceVulkan11Features f11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
  VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  VkPhysicalDeviceSubgroupSizeControlFeatures fsc{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES};
  VkPhysicalDeviceShaderAtomicFloatFeaturesEXT fa{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_FEATURES_EXT};
  VkPhysicalDeviceShaderAtomicFloat2FeaturesEXT fa2{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_FLOAT_2_FEATURES_EXT};
  Chain chain(&f.pNext);
  if (v.v12) {
    chain.link(f11);
    chain.link(f12);
  }
  if (v.v13)
    chain.link(f13);
  else if (v.size_control)
    chain.link(fsc);
  const bool has_af = q.has_extension(VK_EXT_SHADER_ATOMIC_FLOAT_EXTENSION_NAME);
  const bool has_af2 = q.has_extension(VK_EXT_SHADER_ATOMIC_FLOAT_2_EXTENSION_NAME);
  if (has_af) chain.link(fa);
  if (has_af2) chain.link(fa2);
  vkGetPhysicalDeviceFeatures2(pd, &f);
  c.float64 = f.features.shaderFloat64;
  c.int64 = f.features.shaderInt64;
  c.int16 = f.features.shaderInt16;
  if (v.v12) {
    c.storage_buffer_16bit = f11.storageBuffer16BitAccess;
    c.float16 = f12.shaderFloat16;
    c.int8 = f12.shaderInt8;
    c.storage_buffer_8bit = f12.storageBuffer8BitAccess;
    c.buffer_int64_atomics = f12.shaderBufferInt64Atomics;
    c.shared_int64_atomics = f12.shaderSharedInt64Atomics;
    c.host_query_reset = f12.hostQueryReset;
  }
  c.subgroup_size_control = v.v13 ? f13.subgroupSizeControl : (v.size_control && fsc.subgroupSizeControl);
  c.buffer_float32_atomic_add = has_af && fa.shaderBufferFloat32AtomicAdd;
  c.shared_float32_atomic_add = has_af && fa.shaderSharedFloat32AtomicAdd;
  c.buffer_float32_atomic_min_max = has_af2 && fa2.shaderBufferFloat32AtomicMinMax;
  c.push_descriptors = q.has_extension(VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME);
}

// Device-local memory and whether the host can map it cheaply (unified memory).
void query_memory(VkPhysicalDevice pd, Capabilities& c) {
  VkPhysicalDeviceMemoryProperties mp{};
  vkGetPhysicalDeviceMemoryProperties(pd, &mp);
  for (uint32_t h = 0; h < mp.memoryHeapCount; ++h)
    if (mp.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) c.device_local_bytes += mp.memoryHeaps[h].size;
  for (uint32_t t = 0; t < mp.memoryTypeCount; ++t) {
    const auto fl = mp.memoryTypes[t].propertyFlags;
    // Unified: CPU and integrated devices whose device-local memory the host can map. A
    // discrete GPU's resizable BAR is also DEVICE_LOCAL|HOST_VISIBLE but is slow to read back.
    const bool mappable = (fl & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) && (fl & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT);
    if (mappable && (c.type == "cpu" || c.type == "integrated")) c.unified_memory = true;
  }
  if (c.max_memory_allocation == 0) c.max_memory_allocation = 1ull << 30;  // Vulkan 1.1 guarantee
}

// The compute queue family: prefer one without graphics (async compute on discrete GPUs);
// timestamps are usable when that family has valid timestamp bits.
void query_queues(VkPhysicalDevice pd, Capabilities& c) {
  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> families(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, families.data());
  for (uint32_t i = 0; i < nq; ++i) {
    const auto fl = families[i].queueFlags;
    if (!(fl & VK_QUEUE_COMPUTE_BIT) || families[i].queueCount == 0) continue;
    const bool dedicated = !(fl & VK_QUEUE_GRAPHICS_BIT);
    if (c.compute_queue_family == UINT32_MAX || (dedicated && !c.dedicated_compute_queue)) {
      c.compute_queue_family = i;
      c.dedicated_compute_queue = dedicated;
      c.timestamp_valid_bits = families[i].timestampValidBits;
    }
  }
  c.timestamps = c.timestamp_valid_bits > 0;
}

}  // namespace

DeviceQuery query_device(VkPhysicalDevice pd, uint32_t index) {
  DeviceQuery q;
  Capabilities& c = q.caps;
  c.index = index;
  q.extensions = query_extensions(pd);
  VkPhysicalDeviceProperties base{};
  vkGetPhysicalDeviceProperties(pd, &base);
  c.api_version = base.apiVersion;
  const bool v13 = base.apiVersion >= VK_API_VERSION_1_3;
  const Versions v{base.apiVersion >= VK_API_VERSION_1_2, v13,
                   v13 || q.has_extension(VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME)};
  query_properties(pd, v, c);
  query_features(pd, v, q, c);
  query_memory(pd, c);
  query_queues(pd, c);
  return q;
}

}  // namespace auface::vk
