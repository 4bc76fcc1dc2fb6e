// auface train CONFIG -o RUN_DIR [--resume]: the multi-stage training (train/run.h).
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "cli.h"
#include "model/face_model.h"
#include "train/run.h"

namespace auface::app {

namespace {

struct TrainCommand {
  std::string config, out, model;
  bool resume = false, quiet = false, no_prefetch = false;
  int64_t stop_after = -1;
  DeviceOptions dev;
};

void print_summary(const train::RunSummary& s, const std::string& device) {
  std::printf(
      "train: %lld/%lld steps (%.1f images/s on %s, %lld skipped, %lld unreadable images)%s%s; last "
      "checkpoint %s\n",
      (long long)s.steps, (long long)s.total_steps, s.images_per_s, device.c_str(), (long long)s.skipped,
      (long long)s.skipped_rows, s.resumed_from.empty() ? "" : "; resumed from ", s.resumed_from.c_str(),
      s.last_checkpoint.c_str());
  if (s.val_vertex_error_mm >= 0)
    std::printf(
        "validation: landmark RMSE %.2f px, vertex error %.3f mm (mean face %.3f mm), aligned %.3f mm (mean "
        "face %.3f mm), AU F1 %.3f\n",
        s.val_landmark_rmse_px, s.val_vertex_error_mm, s.mean_face_vertex_error_mm, s.val_aligned_error_mm,
        s.mean_face_aligned_error_mm, s.val_au_f1);
}

int run_train(const TrainCommand& o) {
  train::TrainConfig cfg = train::read_config(o.config);
  if (!o.model.empty()) cfg.model = o.model;
  if (cfg.model.empty())
    if (const char* e = std::getenv("AUFACE_MODEL")) cfg.model = e;
  if (!cfg.model.empty()) cfg.model = std::filesystem::absolute(cfg.model).string();  // checkpoints name it
  vk::Context ctx(context_options(o.dev));
  const train::RunSummary s =
      train::run_training(ctx, cfg, train::RunOptions{o.out, o.resume, o.quiet, o.stop_after, !o.no_prefetch});
  print_summary(s, ctx.caps().name);
  return 0;
}

}  // namespace

void register_train(CLI::App& app, Action& action) {
  auto o = std::make_shared<TrainCommand>();
  CLI::App* c =
      app.add_subcommand("train", "Train the AU-aware regressor through the stages of a config (Algorithm 1)");
  c->add_option("CONFIG", o->config, "Training config (YAML; configs/synth-small.yaml, configs/paper.yaml)")
      ->required();
  c->add_option("-o,--output", o->out, "Run folder: checkpoints/, metrics.jsonl, config.yaml")->required();
  c->add_flag("--resume", o->resume, "Continue from the newest valid checkpoint in the run folder");
  c->add_option("--model", o->model, "Face model, overriding the config's 'model' (default: $AUFACE_MODEL)");
  c->add_option("--stop-after", o->stop_after, "Stop after this global step (checkpoints as configured)");
  c->add_flag("--quiet", o->quiet, "No progress output");
  c->add_flag("--no-prefetch", o->no_prefetch,
              "Load each batch when its step starts (default: the next one loads during the step)");
  add_device_options(*c, o->dev);
  c->callback([o, &action] { action = [o] { return run_train(*o); }; });
}

}  // namespace auface::app
