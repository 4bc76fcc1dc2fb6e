// The option helpers every command shares (app/cli.h).
#include "cli.h"

#include <cmath>
#include <cstdlib>
#include <string>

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
    }
  }
  for (const CLI::App* sub : app.get_subcommands())
    if (std::string e = non_finite_option(*sub); !e.empty()) return e;
  return "";
}

void add_input_options(CLI::App& app, results::InputReading& r, const std::string& max_frames_help) {
  app.add_option("--every", r.frames.every, "Keep one frame in K of a folder or video")->check(positive());
  app.add_option("--max-frames", r.frames.max_frames, max_frames_help)->check(non_negative());
  app.add_flag("--allow-truncated", r.allow_truncated,
               "Use a truncated or partly corrupt image (what decoded) with a warning, instead of refusing it");
}

}  // namespace auface::app
