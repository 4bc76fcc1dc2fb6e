#pragma once
#include <cstdint>
#include <string>
#include <string_view>

#include "error.h"
#include "vk/api.h"

namespace auface::vk {

const char* result_name(VkResult r);

// A Vulkan call failed. `operation` names what we were doing ("vkQueueSubmit (recorder 'step')").
class VulkanError : public Error {
 public:
  VulkanError(VkResult r, const std::string& operation, const std::string& advice = {});
  VkResult result() const { return result_; }
  const std::string& operation() const { return operation_; }

 private:
  VkResult result_;
  std::string operation_;
};

class DeviceLost : public VulkanError {
 public:
  explicit DeviceLost(const std::string& operation);
};

class OutOfMemory : public VulkanError {
 public:
  OutOfMemory(VkResult r, const std::string& operation, uint64_t requested_bytes);
  uint64_t requested_bytes() const { return requested_; }

 private:
  uint64_t requested_;
};

// No Vulkan loader, no Vulkan device, or no device matching the user's choice.
class NoVulkan : public Error {
 public:
  explicit NoVulkan(const std::string& what) : Error(what) {}
};

[[noreturn]] void throw_result(VkResult r, std::string_view operation, uint64_t bytes);

// Throws the right exception for a failed VkResult; no-op for VK_SUCCESS.
inline void check(VkResult r, std::string_view operation, uint64_t bytes = 0) {
  if (r != VK_SUCCESS) throw_result(r, operation, bytes);
}

std::string format_bytes(uint64_t bytes);

}  // namespace auface::vk
