// auface synth --model M -o DIR: a synthetic training set (data/synth.h).
#include <cstdio>
#include <cstdlib>

#include "cli.h"
#include "data/synth.h"
#include "error.h"
#include "model/face_model.h"

namespace auface::app {

namespace {

struct SynthCommand {
  std::string model, out;
  data::SynthOptions synth;
  DeviceOptions dev;
};

int run_synth(const SynthCommand& o) {
  std::string path = o.model;
  if (path.empty())
    if (const char* e = std::getenv("AUFACE_MODEL")) path = e;
  if (path.empty()) throw InputError("synth: --model is required (or set AUFACE_MODEL)");
  const model::FaceModel m = model::load_model(path);
  vk::Context ctx(context_options(o.dev));
  const data::SynthReport r = data::synthesize(ctx, m, o.out, o.synth);
  std::printf("synth: %lld images (%lld train, %lld val) in %.1f s; manifest %s\n", (long long)r.images,
              (long long)r.train, (long long)r.val, r.seconds, r.manifest.c_str());
  return 0;
}

}  // namespace

void register_synth(CLI::App& app, Action& action) {
  auto o = std::make_shared<SynthCommand>();
  CLI::App* c = app.add_subcommand(
      "synth", "Render a synthetic training set: images, landmarks, AU labels, ground truth, manifest");
  c->add_option("--model", o->model, "Face model (.h5; default: $AUFACE_MODEL)");
  c->add_option("-o,--output", o->out, "Output folder (manifest.jsonl is written last)")->required();
  c->add_option("--subjects", o->synth.subjects, "Subjects (identities)")->check(CLI::Range(1, 100000));
  c->add_option("--frames", o->synth.frames, "Frames per subject (several give triplets)")->check(CLI::Range(1, 1000));
  c->add_option("--size", o->synth.size, "Image side in pixels")->check(CLI::Range(32, 1024));
  c->add_option("--seed", o->synth.seed, "Random seed");
  c->add_option("--unknown-share", o->synth.unknown_share, "Share of AU labels written as 9 (not coded)")
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--val-share", o->synth.val_share, "Share of subjects in the validation split")
      ->check(CLI::Range(0.0, 0.99));
  c->add_option("--max-yaw", o->synth.max_yaw_deg, "Largest head turn in degrees")->check(CLI::Range(0.0, 80.0));
  c->add_option("--blur-share", o->synth.blur_share, "Share of images blurred (Gaussian, sigma 0.3 to --max-blur)")
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--max-blur", o->synth.max_blur_px, "Largest blur sigma in pixels")->check(CLI::Range(0.3, 10.0));
  c->add_option("--jpeg-share", o->synth.jpeg_share, "Share of images written as JPEG (quality --jpeg-min to 90)")
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--jpeg-min", o->synth.jpeg_quality_min, "Lowest JPEG quality")->check(CLI::Range(5, 90));
  add_device_options(*c, o->dev);
  c->callback([o, &action] { action = [o] { return run_synth(*o); }; });
}

}  // namespace auface::app
