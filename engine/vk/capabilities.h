#pragma once
// What a physical device can do, queried once; the rest of the code asks this table
// instead of calling Vulkan property queries. Feature flags here are the ones *enabled*
// on the logical device (for a listed-but-unopened device: the supported ones).
#include <array>
#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "vk/api.h"

namespace auface::vk {

struct Capabilities {
  // identity
  uint32_t index = 0;                                // position in vkEnumeratePhysicalDevices
  std::string name, driver_name, driver_info, type;  // type: discrete|integrated|virtual|cpu|other
  uint32_t vendor_id = 0, device_id = 0, api_version = 0, driver_version = 0;
  std::array<uint8_t, 16> pipeline_cache_uuid{};
  // compute limits
  uint32_t max_workgroup_invocations = 0;
  std::array<uint32_t, 3> max_workgroup_size{}, max_workgroup_count{};
  uint32_t max_shared_memory = 0, max_push_constants = 0;
  uint64_t max_storage_buffer_range = 0, min_storage_buffer_offset_alignment = 0;
  uint64_t max_memory_allocation = 0, device_local_bytes = 0, non_coherent_atom = 0;
  bool unified_memory = false;  // a device-local memory type is also host-visible
  // subgroups
  uint32_t subgroup_size = 0, min_subgroup_size = 0, max_subgroup_size = 0;
  bool subgroup_basic = false, subgroup_vote = false, subgroup_arithmetic = false, subgroup_ballot = false,
       subgroup_shuffle = false, subgroup_shuffle_relative = false, subgroup_clustered = false, subgroup_quad = false,
       subgroup_size_control = false;
  // timing
  bool timestamps = false;
  uint32_t timestamp_valid_bits = 0;
  double timestamp_period_ns = 0.0;
  // arithmetic and storage features
  bool float64 = false, int64 = false, int16 = false, float16 = false, int8 = false;
  bool storage_buffer_16bit = false, storage_buffer_8bit = false;
  bool buffer_int64_atomics = false, shared_int64_atomics = false;
  bool buffer_float32_atomic_add = false, shared_float32_atomic_add = false;
  bool buffer_float32_atomic_min_max = false;
  bool push_descriptors = false, host_query_reset = false;
  uint32_t compute_queue_family = UINT32_MAX;
  bool dedicated_compute_queue = false;  // a compute queue family without graphics

  std::string api_version_string() const;
};

void to_json(nlohmann::json& j, const Capabilities& c);

}  // namespace auface::vk
