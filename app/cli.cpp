// The option helpers every command shares (app/cli.h).
#include "cli.h"

#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "io/video.h"
#include "results/face_results.h"
#include "results/photo_input.h"

namespace auface::app {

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
      // The engine computes in 32-bit floats: a finite double beyond their range would become
      // inf or 0 (an epsilon of 1e-308 divides by zero).
      const double a = std::fabs(x);
      if (end != v.c_str() && (a > double(FLT_MAX) || (a > 0 && a < double(FLT_MIN))))
        return "option " + o->get_name() + ": '" + v +
               "' is outside the range of a 32-bit float (magnitudes 1.2e-38 to 3.4e38, or 0)";
    }
  }
  for (const CLI::App* sub : app.get_subcommands())
    if (std::string e = non_finite_option(*sub); !e.empty()) return e;
  return "";
}

void add_neutral_options(CLI::App& app, results::NeutralOptions& n) {
  app.add_option("--neutral-quantile", n.quantile,
                 "The person's neutral, from many faces of one person (a video, a folder, photos fitted together): "
                 "per AU this quantile of the fitted intensities; aus.csv's _r, _c and _p columns are the motion "
                 "from it, _raw the fitted alpha (default 0.1)")
      ->check(CLI::Range(0.0, 0.99));
  app.add_option("--neutral-min-faces", n.min_faces,
                 "Faces of one person needed for the person's neutral (default 10; fewer: the fitted alpha as it is)")
      ->check(CLI::Range(size_t(2), size_t(1) << 30));
  app.add_flag(
      "--no-neutral", [&n](int64_t) { n.enabled = false; },
      "Report the fitted AU intensities as they are, also for many faces of one person");
}

bool one_sequence(const std::vector<std::string>& inputs) {
  return inputs.size() == 1 && (std::filesystem::is_directory(inputs[0]) || io::is_video_file(inputs[0]));
}

void add_input_options(CLI::App& app, results::InputReading& r, const std::string& max_frames_help) {
  app.add_option("--every", r.frames.every, "Keep one frame in K of a folder or video")->check(positive());
  app.add_option("--max-frames", r.frames.max_frames, max_frames_help)->check(non_negative());
  app.add_flag("--allow-truncated", r.allow_truncated,
               "Use a truncated or partly corrupt image (what decoded) with a warning, instead of refusing it");
}

}  // namespace auface::app
