// auface: 3D face reconstruction and action-unit detection on Vulkan compute.
#include <cstdio>
#include <exception>

#include "cli.h"
#include "error.h"
#include "version.h"
#include "vk/result.h"

namespace auface::cli {

void add_device_options(CLI::App& app, DeviceOptions& o) {
  app.add_option("--device", o.device,
                 "Vulkan device: index from 'auface devices' or part of its name (default: $AUFACE_DEVICE, "
                 "else discrete > integrated > CPU)");
  app.add_flag("--validation", o.validation, "Enable the Khronos validation layer (also: AUFACE_VALIDATION=1)");
}

vk::ContextOptions context_options(const DeviceOptions& d) {
  vk::ContextOptions o;
  if (!d.device.empty()) o.device = d.device;
  if (d.validation) o.validation = true;
  return o;
}

}  // namespace auface::cli

int main(int argc, char** argv) {
  CLI::App app{"auface: AU-aware 3D face reconstruction and 3D action-unit detection on Vulkan compute"};
  app.set_version_flag("--version", std::string("auface ") + AUFACE_VERSION_STRING + " (" + AUFACE_GIT_DESCRIBE + ")");
  app.require_subcommand(1);
  auface::cli::Action action;
  auface::cli::register_devices(app, action);
  CLI::App* model_app = auface::cli::register_model(app, action);
  auface::cli::register_render(app, *model_app, action);
  auface::cli::register_fit(app, action);
  auface::cli::register_landmarks(app, action);
  auface::cli::register_prior(app, action);
  auface::cli::register_net(app, action);
  auface::cli::register_train(app, action);
  auface::cli::register_reconstruct(app, action);
  auface::cli::register_eval(app, action);
  auface::cli::register_report(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive here too, with status 0; usage errors exit with 2.
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return action ? action() : 0;
  } catch (const auface::vk::NoVulkan& e) {
    std::fprintf(stderr, "auface: error: %s\n", e.what());
    return 3;
  } catch (const auface::InputError& e) {
    std::fprintf(stderr, "auface: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "auface: error: %s\n", e.what());
    return 1;
  }
}
