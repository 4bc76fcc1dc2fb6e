#pragma once
// The Vulkan instance (+ the validation layer's messenger) and the physical devices it lists;
// no logical device yet (vk/context.h builds one on a chosen device).
#include <mutex>
#include <string>
#include <vector>

#include "vk/api.h"
#include "vk/capabilities.h"

namespace auface::vk {

// A validation-layer (or loader error) message as the debug messenger delivered it.
struct ValidationMessage {
  std::string severity;  // "error" | "warning"
  std::string id;        // VUID or message id name
  std::string text;
};

// The instance and the list of physical devices; no logical device yet.
class Instance {
 public:
  explicit Instance(bool validation, bool print_validation = true);
  ~Instance();
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;

  VkInstance handle() const { return instance_; }
  bool validation() const { return validation_; }
  const std::vector<VkPhysicalDevice>& physical_devices() const { return physical_; }
  // Supported capabilities of every device, in enumeration order.
  const std::vector<Capabilities>& devices() const { return devices_; }
  // Index of the device a Context would choose for `selector` ("" = automatic).
  // Throws NoVulkan naming the selector and listing the devices when nothing matches.
  uint32_t choose(const std::string& selector) const;

  // Messages collected so far; take_messages() empties the list.
  std::vector<ValidationMessage> take_messages();
  size_t message_count() const;
  void record_message(ValidationMessage m);

 private:
  void destroy();
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  bool validation_ = false, print_ = true;
  std::vector<VkPhysicalDevice> physical_;
  std::vector<Capabilities> devices_;
  mutable std::mutex msg_mutex_;
  std::vector<ValidationMessage> messages_;
};

}  // namespace auface::vk
