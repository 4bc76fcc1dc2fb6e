// auface: 3D face reconstruction and action-unit detection on Vulkan compute.
#include <cmath>
#include <cstdio>
#include <cstdlib>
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

// Every floating-point option must be finite: CLI11's PositiveNumber and Range checks let NaN
// through (every comparison with NaN is false), and a NaN weight silently switches a term off.
// One check over every parsed option of type FLOAT, after parsing. Returns the complaint.
std::string non_finite_option(const CLI::App& app) {
  for (const CLI::Option* o : app.get_options()) {
    if (o->get_type_name().find("FLOAT") == std::string::npos) continue;
    for (const std::string& v : o->results()) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (end != v.c_str() && !std::isfinite(x))
        return "option " + o->get_name() + ": '" + v + "' is not a finite number";
    }
  }
  for (const CLI::App* sub : app.get_subcommands())
    if (std::string e = non_finite_option(*sub); !e.empty()) return e;
  return "";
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
  auface::cli::register_data(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive here too, with status 0; usage errors exit with 2.
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (const std::string e = auface::cli::non_finite_option(app); !e.empty()) {
    std::fprintf(stderr, "auface: error: %s\n", e.c_str());
    return 2;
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
