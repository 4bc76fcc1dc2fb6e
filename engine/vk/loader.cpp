#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <string>

#include "vk/api.h"
#include "vk/result.h"

namespace auface::vk {

#define AUFACE_VK_DEFINE(name) PFN_##name name = nullptr;
AUFACE_VK_GLOBAL_FUNCS(AUFACE_VK_DEFINE)
AUFACE_VK_INSTANCE_FUNCS(AUFACE_VK_DEFINE)
AUFACE_VK_INSTANCE_EXT_FUNCS(AUFACE_VK_DEFINE)
AUFACE_VK_DEVICE_FUNCS(AUFACE_VK_DEFINE)
AUFACE_VK_DEVICE_EXT_FUNCS(AUFACE_VK_DEFINE)
#undef AUFACE_VK_DEFINE

namespace {
PFN_vkGetInstanceProcAddr g_get_instance_proc = nullptr;
std::mutex g_mutex;

const char* kInstallAdvice =
    "Install the Vulkan loader and a driver: 'apt-get install libvulkan1 mesa-vulkan-drivers' "
    "(mesa-vulkan-drivers provides lavapipe, a CPU implementation), or your GPU vendor's driver";
}  // namespace

void load_loader() {
  std::lock_guard lock(g_mutex);
  if (g_get_instance_proc) return;
  const char* env = std::getenv("AUFACE_VULKAN_LIBRARY");
  const std::string lib = (env && *env) ? env : "libvulkan.so.1";
  void* handle = dlopen(lib.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = dlerror();
    throw NoVulkan("could not load the Vulkan loader '" + lib + "' (" + (why ? why : "unknown reason") + "). " +
                   kInstallAdvice);
  }
  g_get_instance_proc = reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(handle, "vkGetInstanceProcAddr"));
  if (!g_get_instance_proc) {
    dlclose(handle);
    throw NoVulkan("'" + lib + "' has no vkGetInstanceProcAddr: it is not a Vulkan loader. " + kInstallAdvice);
  }
#define AUFACE_VK_LOAD(name) name = reinterpret_cast<PFN_##name>(g_get_instance_proc(VK_NULL_HANDLE, #name));
  AUFACE_VK_GLOBAL_FUNCS(AUFACE_VK_LOAD)
#undef AUFACE_VK_LOAD
  if (!vkCreateInstance || !vkEnumerateInstanceExtensionProperties || !vkEnumerateInstanceLayerProperties) {
    g_get_instance_proc = nullptr;
    throw NoVulkan("the Vulkan loader '" + lib + "' is incomplete (no vkCreateInstance). " + kInstallAdvice);
  }
}

void load_instance_functions(VkInstance instance) {
  std::lock_guard lock(g_mutex);
#define AUFACE_VK_LOAD(name) name = reinterpret_cast<PFN_##name>(g_get_instance_proc(instance, #name));
  AUFACE_VK_INSTANCE_FUNCS(AUFACE_VK_LOAD)
  AUFACE_VK_INSTANCE_EXT_FUNCS(AUFACE_VK_LOAD)
  AUFACE_VK_DEVICE_FUNCS(AUFACE_VK_LOAD)
  AUFACE_VK_DEVICE_EXT_FUNCS(AUFACE_VK_LOAD)
#undef AUFACE_VK_LOAD
#define AUFACE_VK_REQUIRE(name) \
  if (!name) throw NoVulkan(std::string("the Vulkan loader lacks ") + #name + ". " + kInstallAdvice);
  AUFACE_VK_INSTANCE_FUNCS(AUFACE_VK_REQUIRE)
  AUFACE_VK_DEVICE_FUNCS(AUFACE_VK_REQUIRE)
#undef AUFACE_VK_REQUIRE
}

}  // namespace auface::vk
