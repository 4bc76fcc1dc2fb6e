// Instance creation, validation messages, physical-device capabilities and device choice.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "version.h"
#include "vk/instance.h"
#include "vk/instance_internal.h"
#include "vk/result.h"

namespace auface::vk {

std::string getenv_str(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::string(v) : std::string();
}

std::string Capabilities::api_version_string() const {
  return std::to_string(VK_API_VERSION_MAJOR(api_version)) + "." + std::to_string(VK_API_VERSION_MINOR(api_version)) +
         "." + std::to_string(VK_API_VERSION_PATCH(api_version));
}

void to_json(nlohmann::json& j, const Capabilities& c) {
  j = nlohmann::json{
      {"index", c.index},
      {"name", c.name},
      {"type", c.type},
      {"vendor_id", c.vendor_id},
      {"device_id", c.device_id},
      {"api_version", c.api_version_string()},
      {"driver_name", c.driver_name},
      {"driver_info", c.driver_info},
      {"compute",
       {{"max_workgroup_invocations", c.max_workgroup_invocations},
        {"max_workgroup_size", c.max_workgroup_size},
        {"max_workgroup_count", c.max_workgroup_count},
        {"max_shared_memory_bytes", c.max_shared_memory},
        {"max_push_constants_bytes", c.max_push_constants},
        {"max_storage_buffer_range_bytes", c.max_storage_buffer_range},
        {"min_storage_buffer_offset_alignment", c.min_storage_buffer_offset_alignment},
        {"queue_family", c.compute_queue_family},
        {"dedicated_compute_queue", c.dedicated_compute_queue}}},
      {"memory",
       {{"device_local_bytes", c.device_local_bytes},
        {"max_allocation_bytes", c.max_memory_allocation},
        {"unified", c.unified_memory}}},
      {"subgroup",
       {{"size", c.subgroup_size},
        {"min_size", c.min_subgroup_size},
        {"max_size", c.max_subgroup_size},
        {"size_control", c.subgroup_size_control},
        {"basic", c.subgroup_basic},
        {"vote", c.subgroup_vote},
        {"arithmetic", c.subgroup_arithmetic},
        {"ballot", c.subgroup_ballot},
        {"shuffle", c.subgroup_shuffle},
        {"shuffle_relative", c.subgroup_shuffle_relative},
        {"clustered", c.subgroup_clustered},
        {"quad", c.subgroup_quad}}},
      {"timestamps",
       {{"supported", c.timestamps}, {"valid_bits", c.timestamp_valid_bits}, {"period_ns", c.timestamp_period_ns}}},
      {"features",
       {{"float64", c.float64},
        {"int64", c.int64},
        {"int16", c.int16},
        {"float16", c.float16},
        {"int8", c.int8},
        {"storage_buffer_16bit", c.storage_buffer_16bit},
        {"storage_buffer_8bit", c.storage_buffer_8bit},
        {"buffer_int64_atomics", c.buffer_int64_atomics},
        {"shared_int64_atomics", c.shared_int64_atomics},
        {"buffer_float32_atomic_add", c.buffer_float32_atomic_add},
        {"shared_float32_atomic_add", c.shared_float32_atomic_add},
        {"buffer_float32_atomic_min_max", c.buffer_float32_atomic_min_max},
        {"push_descriptors", c.push_descriptors},
        {"host_query_reset", c.host_query_reset}}},
  };
}

static VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                     VkDebugUtilsMessageTypeFlagsEXT types,
                                                     const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  const bool is_error = severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  const bool is_validation = types & VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  // Validation warnings and errors count; general (loader) messages only when they are errors;
  // performance hints are not correctness problems and are ignored.
  if (!(is_validation || (is_error && (types & VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT)))) return VK_FALSE;
  ValidationMessage m;
  m.severity = is_error ? "error" : "warning";
  m.id = data->pMessageIdName ? data->pMessageIdName : "";
  m.text = data->pMessage ? data->pMessage : "";
  static_cast<Instance*>(user)->record_message(std::move(m));
  return VK_FALSE;
}

static bool has_layer(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](auto& l) { return std::strcmp(l.layerName, name) == 0; });
}

static std::vector<std::string> instance_extensions(const char* layer) {
  uint32_t n = 0;
  vkEnumerateInstanceExtensionProperties(layer, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateInstanceExtensionProperties(layer, &n, ext.data());
  std::vector<std::string> out;
  for (auto& e : ext) out.emplace_back(e.extensionName);
  return out;
}

static bool contains(const std::vector<std::string>& v, const char* s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

static const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

Instance::Instance(bool validation, bool print_validation) : validation_(validation), print_(print_validation) {
  load_loader();
  uint32_t loader_version = VK_API_VERSION_1_0;
  if (vkEnumerateInstanceVersion) vkEnumerateInstanceVersion(&loader_version);
  if (loader_version < VK_API_VERSION_1_2)
    throw NoVulkan("the Vulkan loader supports only Vulkan " + std::to_string(VK_API_VERSION_MAJOR(loader_version)) +
                   "." + std::to_string(VK_API_VERSION_MINOR(loader_version)) +
                   "; auface needs 1.2 or newer: update libvulkan1");

  std::vector<const char*> layers, extensions;
  const auto exts = instance_extensions(nullptr);
  if (contains(exts, VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME))
    extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
  bool validation_features = false;
  if (validation_) {
    if (!has_layer(kValidationLayer))
      throw NoVulkan(std::string("validation was requested (AUFACE_VALIDATION=1 or the library option) but the "
                                 "layer ") +
                     kValidationLayer + " is not installed: apt-get install vulkan-validationlayers");
    layers.push_back(kValidationLayer);
    const auto layer_exts = instance_extensions(kValidationLayer);
    if (!contains(exts, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) && !contains(layer_exts, VK_EXT_DEBUG_UTILS_EXTENSION_NAME))
      throw NoVulkan("validation needs VK_EXT_debug_utils, which this Vulkan loader does not offer");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    validation_features = contains(layer_exts, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    if (validation_features) extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
  }

  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "auface";
  app.applicationVersion = VK_MAKE_API_VERSION(0, AUFACE_VERSION_MAJOR, AUFACE_VERSION_MINOR, AUFACE_VERSION_PATCH);
  app.pEngineName = "auface";
  app.engineVersion = app.applicationVersion;
  app.apiVersion = VK_API_VERSION_1_3;

  VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messenger_info.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = debug_callback;
  messenger_info.pUserData = this;

  // Synchronization validation catches missing barriers, which the recorder is responsible for.
  VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = enables;
  if (validation_features) messenger_info.pNext = &features;

  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  info.enabledLayerCount = static_cast<uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  if (contains(exts, VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME))
    info.flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
  if (validation_) info.pNext = &messenger_info;  // also catches messages from vkCreateInstance itself

  VkResult r = vkCreateInstance(&info, nullptr, &instance_);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    throw NoVulkan(
        "no Vulkan driver is installed (vkCreateInstance: VK_ERROR_INCOMPATIBLE_DRIVER): install "
        "mesa-vulkan-drivers (lavapipe, runs on the CPU) or your GPU vendor's Vulkan driver");
  check(r, "vkCreateInstance");
  load_instance_functions(instance_);

  try {
    if (validation_) {
      messenger_info.pNext = nullptr;
      check(vkCreateDebugUtilsMessengerEXT(instance_, &messenger_info, nullptr, &messenger_),
            "vkCreateDebugUtilsMessengerEXT");
    }
    uint32_t n = 0;
    r = vkEnumeratePhysicalDevices(instance_, &n, nullptr);
    if (r != VK_INCOMPLETE) check(r, "vkEnumeratePhysicalDevices");
    physical_.resize(n);
    r = vkEnumeratePhysicalDevices(instance_, &n, physical_.data());
    if (r != VK_INCOMPLETE) check(r, "vkEnumeratePhysicalDevices");
    physical_.resize(n);
    for (uint32_t i = 0; i < n; ++i) devices_.push_back(query_device(physical_[i], i).caps);
  } catch (...) {
    destroy();
    throw;
  }
}

void Instance::destroy() {
  if (messenger_ && vkDestroyDebugUtilsMessengerEXT) vkDestroyDebugUtilsMessengerEXT(instance_, messenger_, nullptr);
  messenger_ = VK_NULL_HANDLE;
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

Instance::~Instance() { destroy(); }

void Instance::record_message(ValidationMessage m) {
  if (print_) std::fprintf(stderr, "auface: vulkan validation %s: %s\n", m.severity.c_str(), m.text.c_str());
  std::lock_guard lock(msg_mutex_);
  messages_.push_back(std::move(m));
}

std::vector<ValidationMessage> Instance::take_messages() {
  std::lock_guard lock(msg_mutex_);
  return std::exchange(messages_, {});
}

size_t Instance::message_count() const {
  std::lock_guard lock(msg_mutex_);
  return messages_.size();
}

static std::string lower(std::string s) {
  for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string usable_reason(const Capabilities& c) {
  if (c.api_version < VK_API_VERSION_1_2) return "supports only Vulkan " + c.api_version_string() + " (need 1.2)";
  if (c.compute_queue_family == UINT32_MAX) return "has no compute queue";
  return {};
}

static std::string device_list(const std::vector<Capabilities>& devices) {
  std::string s;
  for (auto& d : devices) {
    s += "\n  " + std::to_string(d.index) + ": " + d.name + " (" + d.type + ", Vulkan " + d.api_version_string() + ")";
    if (auto why = usable_reason(d); !why.empty()) s += " [unusable: " + why + "]";
  }
  return s;
}

uint32_t Instance::choose(const std::string& selector) const {
  if (devices_.empty())
    throw NoVulkan(
        "no Vulkan device found: install mesa-vulkan-drivers (lavapipe, runs on the CPU) or your GPU vendor's "
        "Vulkan driver; if one is installed, check VK_DRIVER_FILES / VK_ICD_FILENAMES");
  if (selector.empty()) {
    auto rank = [](const std::string& type) {
      if (type == "discrete") return 0;
      if (type == "integrated") return 1;
      if (type == "virtual") return 2;
      if (type == "cpu") return 3;
      return 4;
    };
    int best = -1;
    for (auto& d : devices_) {
      if (!usable_reason(d).empty()) continue;
      if (best < 0 || rank(d.type) < rank(devices_[best].type)) best = static_cast<int>(d.index);
    }
    if (best < 0)
      throw NoVulkan("no usable Vulkan device (auface needs Vulkan 1.2 with a compute queue):" + device_list(devices_));
    return static_cast<uint32_t>(best);
  }
  int found = -1;
  const bool numeric = std::all_of(selector.begin(), selector.end(), [](char ch) { return std::isdigit(ch); });
  if (numeric) {
    const unsigned long idx = std::stoul(selector);
    if (idx < devices_.size()) found = static_cast<int>(idx);
  } else {
    for (auto& d : devices_)
      if (lower(d.name).find(lower(selector)) != std::string::npos) {
        found = static_cast<int>(d.index);
        break;
      }
  }
  if (found < 0)
    throw NoVulkan(
        "AUFACE_DEVICE / --device '" + selector +
        "' matches no Vulkan device; give an index or part of a name from this list:" + device_list(devices_));
  if (auto why = usable_reason(devices_[found]); !why.empty())
    throw NoVulkan("device " + std::to_string(found) + " (" + devices_[found].name + ") chosen by '" + selector + "' " +
                   why);
  return static_cast<uint32_t>(found);
}

}  // namespace auface::vk
