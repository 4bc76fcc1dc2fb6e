#pragma once
// A compute pipeline made from an embedded SPIR-V kernel, with its descriptor-set layout
// and pipeline layout derived from the kernel's own reflection.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "vk/api.h"
#include "vk/reflect.h"

namespace auface::vk {

class Context;

// Specialisation constants by constant_id (32-bit values: uint, int or float bits).
struct SpecConstants {
  std::vector<std::pair<uint32_t, uint32_t>> values;
  SpecConstants& set(uint32_t id, uint32_t value) {
    values.emplace_back(id, value);
    return *this;
  }
  std::string key() const;
};

class Kernel {
 public:
  Kernel(Context& ctx, const std::string& name, const SpecConstants& spec);
  ~Kernel();
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  const std::string& name() const { return name_; }
  const KernelLayout& layout() const { return layout_; }
  // Workgroup size after specialisation.
  const std::array<uint32_t, 3>& local_size() const { return local_size_; }
  uint32_t invocations_per_group() const { return local_size_[0] * local_size_[1] * local_size_[2]; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout pipeline_layout() const { return pipeline_layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  bool push_descriptors() const { return push_descriptors_; }

 private:
  void release();
  Context& ctx_;
  std::string name_;
  KernelLayout layout_;
  std::array<uint32_t, 3> local_size_{};
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout pipeline_layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  bool push_descriptors_ = false;
};

}  // namespace auface::vk
