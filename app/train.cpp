// auface train CONFIG -o RUN_DIR [--resume]: the multi-stage training (train/run.h).
#include <cmath>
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

std::string eta_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char b[32];
  std::snprintf(b, sizeof b, "%d:%02d:%02d", int(s / 3600), int(std::fmod(s, 3600) / 60), int(std::fmod(s, 60)));
  return b;
}

// The run's progress on the terminal (stderr); --quiet keeps the warnings and notices only.
class TerminalEvents : public train::RunEvents {
 public:
  explicit TerminalEvents(bool quiet) : quiet_(quiet) {}
  void warning(const std::string& text) override { std::fprintf(stderr, "auface: warning: %s\n", text.c_str()); }
  void notice(const std::string& text) override { std::fprintf(stderr, "auface: %s\n", text.c_str()); }
  void unreadable(const std::string& why) override {
    if (!quiet_) std::fprintf(stderr, "\ntrain: warning: skipped an unreadable image: %s\n", why.c_str());
  }
  void progress(const train::StepProgress& p) override {
    if (quiet_) return;
    std::fprintf(stderr, "\rtrain: stage %d/%d (%s) step %lld/%d  %.1f img/s  ETA %s  loss %.5f  skipped %u   ",
                 p.stage + 1, p.stages, p.stage_name.c_str(), (long long)p.stage_step, p.stage_steps, p.images_per_s,
                 eta_text(p.eta_seconds).c_str(), p.loss, p.skipped);
  }
  void validated(int64_t step, const train::Validation& v) override {
    if (quiet_) return;
    std::fprintf(stderr,
                 "\nvalidation at step %lld: landmark RMSE %.2f px, vertex error %.3f mm (mean face %.3f), aligned "
                 "%.3f mm (mean face %.3f), AU F1 %.3f\n",
                 (long long)step, v.landmark_rmse_px, v.vertex_error_mm, v.mean_face_error_mm, v.aligned_error_mm,
                 v.mean_face_aligned_error_mm, v.au_f1);
  }
  void finished() override {
    if (!quiet_) std::fprintf(stderr, "\n");
  }

 private:
  bool quiet_;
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
  TerminalEvents events(o.quiet);
  const train::RunSummary s =
      train::run_training(ctx, cfg, train::RunOptions{o.out, o.resume, o.stop_after, !o.no_prefetch, &events});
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
  c->add_option("--stop-after", o->stop_after, "Stop after this global step (checkpoints as configured)")
      ->check(positive());
  c->add_flag("--quiet", o->quiet, "No progress output");
  c->add_flag("--no-prefetch", o->no_prefetch,
              "Load each batch when its step starts (default: the next one loads during the step)");
  add_device_options(*c, o->dev);
  c->callback([o, &action] { action = [o] { return run_train(*o); }; });
}

}  // namespace auface::app
