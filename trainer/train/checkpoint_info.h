#pragma once
// What a checkpoint of `auface train` records about its run beside the weights (safetensors
// metadata): one writer (to_metadata, used by the run) and one reader (read_checkpoint_info,
// used by resume, `auface reconstruct`, `auface net forward` and the predictor).
#include <cstdint>
#include <map>
#include <string>

#include "nn/layers.h"
#include "objective/head.h"

namespace auface::train {

struct CheckpointInfo {
  std::string arch;                         // "arch": resnet18 | resnet50 ...
  int64_t size = 0;                         // "run.size": the network's input side in pixels
  nn::NormKind norm = nn::NormKind::Batch;  // "run.norm": batch | group
  bool landmarks = false;                   // "run.landmarks": the landmark input (absent in older files: no)
  std::string model;                        // "run.model": the face model it was trained for ("" = not recorded)
  int64_t step = 0;                         // "run.step": the global step it was written after
  std::string stage;                        // "run.stage": that step's stage
  std::string config_hash;                  // "run.config_hash": the config's FNV-1a hash ("" = not recorded)
  uint64_t seed = 0;                        // "run.seed"
  // "run.alpha_min" / "run.alpha_max" ("inf": none): the head's range of AU intensities. Absent in
  // checkpoints from before the head was bounded: read as [0, inf), with alpha_recorded false.
  objective::AlphaBounds alpha;
  bool alpha_recorded = true;
};

// The metadata entries of `info`, as the run writes them beside nn::save_checkpoint's own.
std::map<std::string, std::string> to_metadata(const CheckpointInfo& info);

// Reads the run's entries of a checkpoint's metadata. InputError naming `path` and the entry
// when arch, run.size, run.norm or run.step is missing or malformed ("not a checkpoint written by
// `auface train`"); the others are optional.
CheckpointInfo read_checkpoint_info(const std::map<std::string, std::string>& metadata, const std::string& path);

}  // namespace auface::train
