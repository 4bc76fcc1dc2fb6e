#pragma once
// Sub-commands of the `auface` program. Each registers its options on the CLI11 app and
// returns the function that runs it once parsing succeeded.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "vk/context.h"

namespace auface::results {
struct InputReading;
struct NeutralOptions;
}  // namespace auface::results

namespace auface::app {

using Action = std::function<int()>;

// Number checks with plain messages (CLI11's own print the range up to DBL_MAX); NaN and
// infinities are refused for every floating-point option in main.cpp.
inline CLI::Validator non_negative() {
  return CLI::Validator(
      [](std::string& v) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        return end != v.c_str() && *end == 0 && x >= 0 ? std::string() : "'" + v + "' must be a number >= 0";
      },
      "NUMBER >= 0");
}
inline CLI::Validator positive() {
  return CLI::Validator(
      [](std::string& v) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        return end != v.c_str() && *end == 0 && x > 0 ? std::string() : "'" + v + "' must be a number > 0";
      },
      "NUMBER > 0");
}

// Options every sub-command that opens a device shares.
struct DeviceOptions {
  std::string device;  // --device, overrides AUFACE_DEVICE
  bool validation = false;
};
void add_device_options(CLI::App& app, DeviceOptions& o);
vk::ContextOptions context_options(const DeviceOptions& o);
// The first non-finite value given to a floating-point option of app or its subcommands, as
// a complaint ("" when all are finite): CLI11 lets NaN through its range checks.
std::string non_finite_option(const CLI::App& app);

// --every, --max-frames (help: `max_frames_help`) and --allow-truncated, for the commands that
// read photos, frame folders and videos (fit, landmarks, reconstruct).
struct InputReading;
void add_input_options(CLI::App& app, results::InputReading& r, const std::string& max_frames_help);
// --neutral-quantile, --neutral-min-faces and --no-neutral (results::NeutralOptions), for the
// commands that write aus.csv from many faces (fit, reconstruct).
void add_neutral_options(CLI::App& app, results::NeutralOptions& n);
// Whether the inputs are one frame folder or one video: consecutive frames of one person.
bool one_sequence(const std::vector<std::string>& inputs);

void register_devices(CLI::App& app, Action& action);
CLI::App* register_model(CLI::App& app, Action& action);
void register_render(CLI::App& app, CLI::App& model_app, Action& action);
void register_fit(CLI::App& app, Action& action);
void register_summary(CLI::App& app, Action& action);
void register_landmarks(CLI::App& app, Action& action);
void register_prior(CLI::App& app, Action& action);
void register_net(CLI::App& app, Action& action);
void register_train(CLI::App& app, Action& action);
void register_synth(CLI::App& app, Action& action);
void register_reconstruct(CLI::App& app, Action& action);
void register_eval(CLI::App& app, Action& action);
void register_report(CLI::App& app, Action& action);
void register_data(CLI::App& app, Action& action);

}  // namespace auface::app
