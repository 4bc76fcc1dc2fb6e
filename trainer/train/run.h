#pragma once
// The multi-stage training run of `auface train` (paper Algorithm 1): the config's stages in
// order, each drawing its batches (plain, subject triplets or AU-labelled rows) from the
// training manifest through the loader into one recorded FaceTrainStep; progress to the
// caller's RunEvents (the library prints nothing), one JSON line per logged step and per validation in RUN_DIR/metrics.jsonl, and
// checkpoints (weights, AdamW state, run state) every N steps and at each stage's end, the
// last K kept. A resumed run continues from the newest valid checkpoint and is bit-identical
// to an uninterrupted one (docs/training.md).
#include <cstdint>
#include <string>

#include "error.h"
#include "train/config.h"
#include "vk/context.h"

namespace auface::train {

// The figures of one validation pass (metrics.jsonl's "validation" lines); -1: not measured
// (no ground truth, no AU labels).
struct Validation {
  double landmark_rmse_px = 0, photometric = 0, vertex_error_mm = -1, mean_face_error_mm = -1, au_f1 = -1;
  // The same after a similarity (Umeyama: scale, rotation, translation) of each shape onto the
  // ground truth: one photo does not tell a face's size from its distance, and NoW aligns too.
  double aligned_error_mm = -1, mean_face_aligned_error_mm = -1;
  int64_t images = 0;
};

// A logged step, as the progress line shows it.
struct StepProgress {
  int stage = 0, stages = 0;  // 0-based stage index, and how many there are
  std::string stage_name;
  int64_t stage_step = 0;  // 1-based within the stage
  int stage_steps = 0;
  double images_per_s = 0, eta_seconds = 0, loss = 0;
  uint32_t skipped = 0;  // steps the optimiser skipped so far (non-finite gradients)
};

// What a run tells its caller while it works; every method has a default that ignores it.
class RunEvents {
 public:
  virtual ~RunEvents() = default;
  // A checkpoint that could not be used (the run tries the previous one).
  virtual void warning(const std::string& /*text*/) {}
  // A fact about how the run starts ("no checkpoint in ...: starting from the beginning").
  virtual void notice(const std::string& /*text*/) {}
  // An image that could not be read and was replaced in its batch.
  virtual void unreadable(const std::string& /*why*/) {}
  virtual void progress(const StepProgress& /*p*/) {}
  virtual void validated(int64_t /*step*/, const Validation& /*v*/) {}
  virtual void finished() {}  // the last step ran
};

struct RunOptions {
  std::string out;  // RUN_DIR
  bool resume = false;
  int64_t stop_after = -1;      // stop after this global step (an interruption, for tests and budgets)
  bool prefetch = true;         // load the next step's batch on a worker thread during this step
  RunEvents* events = nullptr;  // null: nothing is reported
};

// Resuming from a checkpoint of another config (its "run.config_hash"): fatal, unlike a
// checkpoint that cannot be read (the run tries the previous one).
struct ConfigMismatch : InputError {
  using InputError::InputError;
};

struct RunSummary {
  int64_t steps = 0, skipped = 0, total_steps = 0;  // skipped: steps with a non-finite gradient
  int64_t skipped_rows = 0;                         // unreadable images replaced in their batch
  double seconds = 0, images_per_s = 0;
  std::string last_checkpoint, resumed_from;
  double val_landmark_rmse_px = -1, val_vertex_error_mm = -1, val_au_f1 = -1, mean_face_vertex_error_mm = -1;
  double val_aligned_error_mm = -1, mean_face_aligned_error_mm = -1;  // after a similarity onto the truth
};

RunSummary run_training(vk::Context& ctx, const TrainConfig& c, const RunOptions& o);

}  // namespace auface::train
