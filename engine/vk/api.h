#pragma once
// Vulkan entry points, loaded at run time from the system loader (libvulkan.so.1) so that a
// machine without Vulkan gets a clear error instead of a dynamic-linker failure. The
// pointers live in namespace auface::vk and shadow nothing global (VK_NO_PROTOTYPES).
#ifndef VK_NO_PROTOTYPES
#define VK_NO_PROTOTYPES
#endif
#include <vulkan/vulkan.h>

#define AUFACE_VK_GLOBAL_FUNCS(X)           \
  X(vkCreateInstance)                       \
  X(vkEnumerateInstanceExtensionProperties) \
  X(vkEnumerateInstanceLayerProperties)     \
  X(vkEnumerateInstanceVersion)

#define AUFACE_VK_INSTANCE_FUNCS(X)           \
  X(vkDestroyInstance)                        \
  X(vkEnumeratePhysicalDevices)               \
  X(vkGetPhysicalDeviceProperties)            \
  X(vkGetPhysicalDeviceProperties2)           \
  X(vkGetPhysicalDeviceFeatures2)             \
  X(vkGetPhysicalDeviceMemoryProperties)      \
  X(vkGetPhysicalDeviceQueueFamilyProperties) \
  X(vkEnumerateDeviceExtensionProperties)     \
  X(vkCreateDevice)                           \
  X(vkGetDeviceProcAddr)

// Optional instance functions (extensions): may stay null.
#define AUFACE_VK_INSTANCE_EXT_FUNCS(X) \
  X(vkCreateDebugUtilsMessengerEXT)     \
  X(vkDestroyDebugUtilsMessengerEXT)    \
  X(vkSetDebugUtilsObjectNameEXT)

#define AUFACE_VK_DEVICE_FUNCS(X)   \
  X(vkDestroyDevice)                \
  X(vkGetDeviceQueue)               \
  X(vkDeviceWaitIdle)               \
  X(vkQueueSubmit)                  \
  X(vkQueueWaitIdle)                \
  X(vkCreateBuffer)                 \
  X(vkDestroyBuffer)                \
  X(vkGetBufferMemoryRequirements)  \
  X(vkAllocateMemory)               \
  X(vkFreeMemory)                   \
  X(vkBindBufferMemory)             \
  X(vkMapMemory)                    \
  X(vkUnmapMemory)                  \
  X(vkFlushMappedMemoryRanges)      \
  X(vkInvalidateMappedMemoryRanges) \
  X(vkCreateShaderModule)           \
  X(vkDestroyShaderModule)          \
  X(vkCreateDescriptorSetLayout)    \
  X(vkDestroyDescriptorSetLayout)   \
  X(vkCreatePipelineLayout)         \
  X(vkDestroyPipelineLayout)        \
  X(vkCreateComputePipelines)       \
  X(vkDestroyPipeline)              \
  X(vkCreatePipelineCache)          \
  X(vkDestroyPipelineCache)         \
  X(vkGetPipelineCacheData)         \
  X(vkCreateDescriptorPool)         \
  X(vkDestroyDescriptorPool)        \
  X(vkResetDescriptorPool)          \
  X(vkAllocateDescriptorSets)       \
  X(vkUpdateDescriptorSets)         \
  X(vkCreateCommandPool)            \
  X(vkDestroyCommandPool)           \
  X(vkAllocateCommandBuffers)       \
  X(vkFreeCommandBuffers)           \
  X(vkBeginCommandBuffer)           \
  X(vkEndCommandBuffer)             \
  X(vkResetCommandBuffer)           \
  X(vkCmdBindPipeline)              \
  X(vkCmdBindDescriptorSets)        \
  X(vkCmdPushConstants)             \
  X(vkCmdDispatch)                  \
  X(vkCmdPipelineBarrier)           \
  X(vkCmdCopyBuffer)                \
  X(vkCmdFillBuffer)                \
  X(vkCmdWriteTimestamp)            \
  X(vkCmdResetQueryPool)            \
  X(vkCreateQueryPool)              \
  X(vkDestroyQueryPool)             \
  X(vkGetQueryPoolResults)          \
  X(vkCreateFence)                  \
  X(vkDestroyFence)                 \
  X(vkResetFences)                  \
  X(vkWaitForFences)

// Optional device functions (extensions): may stay null.
#define AUFACE_VK_DEVICE_EXT_FUNCS(X) X(vkCmdPushDescriptorSetKHR)

namespace auface::vk {

#define AUFACE_VK_DECLARE(name) extern PFN_##name name;
AUFACE_VK_GLOBAL_FUNCS(AUFACE_VK_DECLARE)
AUFACE_VK_INSTANCE_FUNCS(AUFACE_VK_DECLARE)
AUFACE_VK_INSTANCE_EXT_FUNCS(AUFACE_VK_DECLARE)
AUFACE_VK_DEVICE_FUNCS(AUFACE_VK_DECLARE)
AUFACE_VK_DEVICE_EXT_FUNCS(AUFACE_VK_DECLARE)
#undef AUFACE_VK_DECLARE

// Opens the loader (once per process) and fills the global-level pointers.
// Library: $AUFACE_VULKAN_LIBRARY if set, else the platform's loader name.
// Throws NoVulkan with install advice when the loader cannot be opened.
void load_loader();
// Fills instance-level and device-level pointers. Device-level calls go through the loader's
// trampolines, which dispatch on the handle, so several devices can be used at once.
void load_instance_functions(VkInstance instance);

}  // namespace auface::vk
