#pragma once
// The multi-stage training run of `auface train` (paper Algorithm 1): the config's stages in
// order, each drawing its batches (plain, subject triplets or AU-labelled rows) from the
// training manifest through the loader into one recorded FaceTrainStep; progress on the
// terminal, one JSON line per logged step and per validation in RUN_DIR/metrics.jsonl, and
// checkpoints (weights, AdamW state, run state) every N steps and at each stage's end, the
// last K kept. A resumed run continues from the newest valid checkpoint and is bit-identical
// to an uninterrupted one (docs/training.md).
#include <cstdint>
#include <string>

#include "train/config.h"
#include "vk/context.h"

namespace auface::train {

struct RunOptions {
  std::string out;  // RUN_DIR
  bool resume = false;
  bool quiet = false;
  int64_t stop_after = -1;  // stop after this global step (an interruption, for tests and budgets)
  bool prefetch = true;     // load the next step's batch on a worker thread during this step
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
