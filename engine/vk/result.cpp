#include "vk/result.h"

#include <cstdio>

namespace auface::vk {

const char* result_name(VkResult r) {
  switch (r) {
#define AUFACE_CASE(x) \
  case x: return #x;
    AUFACE_CASE(VK_SUCCESS)
    AUFACE_CASE(VK_NOT_READY)
    AUFACE_CASE(VK_TIMEOUT)
    AUFACE_CASE(VK_INCOMPLETE)
    AUFACE_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    AUFACE_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    AUFACE_CASE(VK_ERROR_INITIALIZATION_FAILED)
    AUFACE_CASE(VK_ERROR_DEVICE_LOST)
    AUFACE_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    AUFACE_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    AUFACE_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    AUFACE_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    AUFACE_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    AUFACE_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    AUFACE_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    AUFACE_CASE(VK_ERROR_FRAGMENTED_POOL)
    AUFACE_CASE(VK_ERROR_UNKNOWN)
    AUFACE_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    AUFACE_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    AUFACE_CASE(VK_ERROR_FRAGMENTATION)
    AUFACE_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
    AUFACE_CASE(VK_PIPELINE_COMPILE_REQUIRED)
#undef AUFACE_CASE
    default: return "VK_RESULT_UNKNOWN";
  }
}

static std::string compose(VkResult r, const std::string& operation, const std::string& advice) {
  std::string s = operation + " failed: " + result_name(r) + " (" + std::to_string(static_cast<int>(r)) + ")";
  if (!advice.empty()) s += ". " + advice;
  return s;
}

VulkanError::VulkanError(VkResult r, const std::string& operation, const std::string& advice)
    : Error(compose(r, operation, advice)), result_(r), operation_(operation) {}

DeviceLost::DeviceLost(const std::string& operation)
    : VulkanError(VK_ERROR_DEVICE_LOST, operation,
                  "The GPU device was lost (driver reset, hang or crash); results of this run are "
                  "invalid. Restart the program; if it repeats, update the driver or report the kernel "
                  "that was running") {}

std::string format_bytes(uint64_t bytes) {
  char buf[64];
  const double b = static_cast<double>(bytes);
  if (bytes >= (1ull << 30))
    std::snprintf(buf, sizeof buf, "%.2f GiB", b / (1ull << 30));
  else if (bytes >= (1ull << 20))
    std::snprintf(buf, sizeof buf, "%.2f MiB", b / (1ull << 20));
  else if (bytes >= (1ull << 10))
    std::snprintf(buf, sizeof buf, "%.1f KiB", b / (1ull << 10));
  else
    std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(bytes));
  return buf;
}

OutOfMemory::OutOfMemory(VkResult r, const std::string& operation, uint64_t requested_bytes)
    : VulkanError(r, operation,
                  "Out of " + std::string(r == VK_ERROR_OUT_OF_HOST_MEMORY ? "host" : "device") +
                      " memory while asking for " + format_bytes(requested_bytes) +
                      ": reduce the batch size or image size, or free other GPU work"),
      requested_(requested_bytes) {}

void throw_result(VkResult r, std::string_view operation, uint64_t bytes) {
  const std::string op(operation);
  if (r == VK_ERROR_DEVICE_LOST) throw DeviceLost(op);
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY) throw OutOfMemory(r, op, bytes);
  throw VulkanError(r, op);
}

}  // namespace auface::vk
