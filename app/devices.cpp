// auface devices [--json]: the Vulkan devices, the one auface would choose, and what each can do.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "version.h"
#include "vk/context.h"
#include "vk/result.h"

namespace auface::app {

namespace {

struct DevicesOptions {
  DeviceOptions dev;
  bool json = false;
};

std::string yes(bool b) { return b ? "yes" : "no"; }

int run_devices(const DevicesOptions& o) {
  vk::Instance instance(o.dev.validation || !vk::getenv_str("AUFACE_VALIDATION").empty());
  const std::string selector = o.dev.device.empty() ? vk::getenv_str("AUFACE_DEVICE") : o.dev.device;
  const uint32_t chosen = instance.choose(selector);
  if (o.json) {
    nlohmann::json j;
    j["auface_version"] = AUFACE_VERSION_STRING;
    j["chosen"] = chosen;
    j["devices"] = nlohmann::json::array();
    for (const auto& d : instance.devices()) {
      nlohmann::json dj = d;
      dj["chosen"] = d.index == chosen;
      j["devices"].push_back(dj);
    }
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  for (const auto& d : instance.devices()) {
    std::printf("%s %u: %s (%s, Vulkan %s, %s)\n", d.index == chosen ? "*" : " ", d.index, d.name.c_str(),
                d.type.c_str(), d.api_version_string().c_str(), d.driver_info.c_str());
    std::printf("      subgroup %u (%u..%u)  shared %u KiB  push %u B  max storage buffer %s\n", d.subgroup_size,
                d.min_subgroup_size, d.max_subgroup_size, d.max_shared_memory / 1024, d.max_push_constants,
                vk::format_bytes(d.max_storage_buffer_range).c_str());
    std::printf("      workgroup <= %u invocations, grid %u x %u x %u  memory %s%s\n", d.max_workgroup_invocations,
                d.max_workgroup_count[0], d.max_workgroup_count[1], d.max_workgroup_count[2],
                vk::format_bytes(d.device_local_bytes).c_str(), d.unified_memory ? " (unified)" : "");
    std::printf("      int64 atomics %s  float32 atomic add %s  push descriptors %s  timestamps %s  fp64 %s\n",
                yes(d.buffer_int64_atomics).c_str(), yes(d.buffer_float32_atomic_add).c_str(),
                yes(d.push_descriptors).c_str(), yes(d.timestamps).c_str(), yes(d.float64).c_str());
  }
  std::printf("(* = chosen; select with --device or AUFACE_DEVICE)\n");
  return 0;
}

}  // namespace

void register_devices(CLI::App& app, Action& action) {
  auto o = std::make_shared<DevicesOptions>();
  CLI::App* sub = app.add_subcommand("devices", "List Vulkan devices, the one auface chooses, and their capabilities");
  add_device_options(*sub, o->dev);
  sub->add_flag("--json", o->json, "Machine-readable output");
  sub->callback([o, &action] { action = [o] { return run_devices(*o); }; });
}

}  // namespace auface::app
