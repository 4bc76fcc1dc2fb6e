#pragma once
// Shared between instance.cpp and context.cpp: the full query of one physical device.
#include <string>
#include <vector>

#include "vk/capabilities.h"

namespace auface::vk {

struct DeviceQuery {
  Capabilities caps;  // supported (not yet enabled) capabilities
  std::vector<std::string> extensions;
  bool has_extension(const char* name) const;
};

DeviceQuery query_device(VkPhysicalDevice pd, uint32_t index);
// Empty if the device can run auface, else why not.
std::string usable_reason(const Capabilities& c);

}  // namespace auface::vk
