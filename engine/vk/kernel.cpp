#include "vk/kernel.h"

#include <algorithm>

#include "vk/context.h"
#include "vk/result.h"
#include "vk/spirv_registry.h"

namespace auface::vk {

std::span<const uint32_t> find_spirv(std::string_view name) {
  for (const auto& b : spirv_registry())
    if (name == b.name) return {b.words, b.word_count};
  std::string known;
  for (const auto& b : spirv_registry()) known += std::string(known.empty() ? "" : ", ") + b.name;
  throw Error("no embedded kernel named '" + std::string(name) + "' (known: " + known +
              "); kernels are the files shaders/<name>.comp compiled into the library");
}

bool has_spirv(std::string_view name) {
  for (const auto& b : spirv_registry())
    if (name == b.name) return true;
  return false;
}

std::string SpecConstants::key() const {
  auto v = values;
  std::sort(v.begin(), v.end());
  std::string k;
  for (auto& [id, val] : v) k += "|" + std::to_string(id) + "=" + std::to_string(val);
  return k;
}

Kernel::Kernel(Context& ctx, const std::string& name, const SpecConstants& spec) : ctx_(ctx), name_(name) {
  const auto words = find_spirv(name);
  layout_ = reflect_spirv(words, name);
  local_size_ = layout_.local_size;
  for (auto& [id, value] : spec.values)
    for (int axis = 0; axis < 3; ++axis)
      if (layout_.local_size_spec_id[axis] == static_cast<int32_t>(id)) local_size_[axis] = value;

  const Capabilities& caps = ctx.caps();
  const uint32_t inv = invocations_per_group();
  if (inv > caps.max_workgroup_invocations)
    throw Error("kernel '" + name + "' uses " + std::to_string(inv) + " invocations per workgroup; the device allows " +
                std::to_string(caps.max_workgroup_invocations));
  if (layout_.push_constant_bytes > caps.max_push_constants)
    throw Error("kernel '" + name + "' has a " + std::to_string(layout_.push_constant_bytes) +
                "-byte push-constant block; the device allows " + std::to_string(caps.max_push_constants));

  VkDevice dev = ctx.device();
  std::vector<VkDescriptorSetLayoutBinding> bindings;
  for (auto& b : layout_.bindings)
    bindings.push_back({b.binding, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
  push_descriptors_ = caps.push_descriptors && bindings.size() <= 32;  // maxPushDescriptors is >= 32
  VkDescriptorSetLayoutCreateInfo sl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  sl.flags = push_descriptors_ ? VK_DESCRIPTOR_SET_LAYOUT_CREATE_PUSH_DESCRIPTOR_BIT_KHR : 0;
  sl.bindingCount = static_cast<uint32_t>(bindings.size());
  sl.pBindings = bindings.data();

  VkShaderModule module = VK_NULL_HANDLE;
  try {
    check(vkCreateDescriptorSetLayout(dev, &sl, nullptr, &set_layout_), "vkCreateDescriptorSetLayout (" + name + ")");
    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, layout_.push_constant_bytes};
    VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pl.setLayoutCount = 1;
    pl.pSetLayouts = &set_layout_;
    pl.pushConstantRangeCount = layout_.push_constant_bytes ? 1 : 0;
    pl.pPushConstantRanges = &range;
    check(vkCreatePipelineLayout(dev, &pl, nullptr, &pipeline_layout_), "vkCreatePipelineLayout (" + name + ")");

    VkShaderModuleCreateInfo sm{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    sm.codeSize = words.size() * sizeof(uint32_t);
    sm.pCode = words.data();
    check(vkCreateShaderModule(dev, &sm, nullptr, &module), "vkCreateShaderModule (" + name + ")");

    std::vector<VkSpecializationMapEntry> entries;
    std::vector<uint32_t> data;
    for (auto& [id, value] : spec.values) {
      entries.push_back({id, static_cast<uint32_t>(data.size() * 4), 4});
      data.push_back(value);
    }
    VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(), data.size() * 4, data.data()};
    VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
    ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    ci.stage.module = module;
    ci.stage.pName = "main";
    ci.stage.pSpecializationInfo = entries.empty() ? nullptr : &si;
    ci.layout = pipeline_layout_;
    check(vkCreateComputePipelines(dev, ctx.pipeline_cache(), 1, &ci, nullptr, &pipeline_),
          "vkCreateComputePipelines (" + name + ")");
    ctx.set_name(VK_OBJECT_TYPE_PIPELINE, reinterpret_cast<uint64_t>(pipeline_), name);
  } catch (...) {
    if (module) vkDestroyShaderModule(dev, module, nullptr);
    release();
    throw;
  }
  vkDestroyShaderModule(dev, module, nullptr);
}

Kernel::~Kernel() { release(); }

void Kernel::release() {
  VkDevice dev = ctx_.device();
  if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
  if (pipeline_layout_) vkDestroyPipelineLayout(dev, pipeline_layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
  pipeline_ = VK_NULL_HANDLE;
  pipeline_layout_ = VK_NULL_HANDLE;
  set_layout_ = VK_NULL_HANDLE;
}

}  // namespace auface::vk
