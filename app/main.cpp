// auface: 3D face reconstruction and action-unit detection on Vulkan compute.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "cli.h"
#include "error.h"
#include "version.h"
#include "vk/result.h"

int main(int argc, char** argv) {
  CLI::App app{"auface: AU-aware 3D face reconstruction and 3D action-unit detection on Vulkan compute"};
  app.set_version_flag("--version", std::string("auface ") + AUFACE_VERSION_STRING + " (" + AUFACE_GIT_DESCRIBE + ")");
  app.require_subcommand(1);
  auface::app::Action action;
  auface::app::register_devices(app, action);
  CLI::App* model_app = auface::app::register_model(app, action);
  auface::app::register_render(app, *model_app, action);
  auface::app::register_fit(app, action);
  auface::app::register_summary(app, action);
  auface::app::register_landmarks(app, action);
  auface::app::register_prior(app, action);
  auface::app::register_net(app, action);
  auface::app::register_train(app, action);
  auface::app::register_synth(app, action);
  auface::app::register_reconstruct(app, action);
  auface::app::register_eval(app, action);
  auface::app::register_report(app, action);
  auface::app::register_data(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive here too, with status 0; usage errors exit with 2.
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (const std::string e = auface::app::non_finite_option(app); !e.empty()) {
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
