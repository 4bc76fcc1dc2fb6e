// auface train CONFIG -o RUN_DIR [--resume]: the multi-stage training (trainer/trainer.h);
// auface synth --model M -o DIR: a synthetic training set (trainer/synth.h).
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "cli.h"
#include "model/face_model.h"
#include "trainer/synth.h"
#include "trainer/trainer.h"

namespace auface::cli {

void register_train(CLI::App& app, Action& action) {
  {
    struct Opt {
      std::string config, out, model;
      bool resume = false, quiet = false, no_prefetch = false;
      int64_t stop_after = -1;
      DeviceOptions dev;
    };
    auto o = std::make_shared<Opt>();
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
    c->callback([o, &action] {
      action = [o] {
        train::TrainConfig cfg = train::read_config(o->config);
        if (!o->model.empty()) cfg.model = o->model;
        if (cfg.model.empty())
          if (const char* e = std::getenv("AUFACE_MODEL")) cfg.model = e;
        if (!cfg.model.empty()) cfg.model = std::filesystem::absolute(cfg.model).string();  // checkpoints name it
        vk::Context ctx(context_options(o->dev));
        const train::RunSummary s = train::run_training(
            ctx, cfg, train::RunOptions{o->out, o->resume, o->quiet, o->stop_after, !o->no_prefetch});
        std::printf(
            "train: %lld/%lld steps (%.1f images/s on %s, %lld skipped, %lld unreadable images)%s%s; last "
            "checkpoint %s\n",
            (long long)s.steps, (long long)s.total_steps, s.images_per_s, ctx.caps().name.c_str(), (long long)s.skipped,
            (long long)s.skipped_rows, s.resumed_from.empty() ? "" : "; resumed from ", s.resumed_from.c_str(),
            s.last_checkpoint.c_str());
        if (s.val_vertex_error_mm >= 0)
          std::printf(
              "validation: landmark RMSE %.2f px, vertex error %.3f mm (mean face %.3f mm), aligned %.3f mm (mean "
              "face %.3f mm), AU F1 %.3f\n",
              s.val_landmark_rmse_px, s.val_vertex_error_mm, s.mean_face_vertex_error_mm, s.val_aligned_error_mm,
              s.mean_face_aligned_error_mm, s.val_au_f1);
        return 0;
      };
    });
  }
  {
    struct Opt {
      std::string model, out;
      train::SynthOptions synth;
      DeviceOptions dev;
    };
    auto o = std::make_shared<Opt>();
    CLI::App* c = app.add_subcommand(
        "synth", "Render a synthetic training set: images, landmarks, AU labels, ground truth, manifest");
    c->add_option("--model", o->model, "Face model (.h5; default: $AUFACE_MODEL)");
    c->add_option("-o,--output", o->out, "Output folder (manifest.jsonl is written last)")->required();
    c->add_option("--subjects", o->synth.subjects, "Subjects (identities)")->check(CLI::Range(1, 100000));
    c->add_option("--frames", o->synth.frames, "Frames per subject (several give triplets)")
        ->check(CLI::Range(1, 1000));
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
    c->callback([o, &action] {
      action = [o] {
        std::string path = o->model;
        if (path.empty())
          if (const char* e = std::getenv("AUFACE_MODEL")) path = e;
        if (path.empty()) throw InputError("synth: --model is required (or set AUFACE_MODEL)");
        const model::FaceModel m = model::load_model(path);
        vk::Context ctx(context_options(o->dev));
        const train::SynthReport r = train::synthesize(ctx, m, o->out, o->synth);
        std::printf("synth: %lld images (%lld train, %lld val) in %.1f s; manifest %s\n", (long long)r.images,
                    (long long)r.train, (long long)r.val, r.seconds, r.manifest.c_str());
        return 0;
      };
    });
  }
}

}  // namespace auface::cli
