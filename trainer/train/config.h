#pragma once
// `auface train` configs (YAML, read with yaml-cpp): the model, the network, the data, the
// stages of Algorithm 1 with their loss terms, the optimiser, checkpoints and validation.
// Every key is checked: an unknown key, a wrong type or a value out of range is an InputError
// naming the key (docs/training.md lists them; configs/*.yaml are examples).
#include <cstdint>
#include <string>
#include <vector>

#include "nn/layers.h"
#include "objective/head.h"
#include "objective/objective.h"
#include "objective/stage.h"

namespace auface::train {

struct TrainConfig {
  std::string path;                           // the config file
  std::string model;                          // face model (.h5); relative paths: against the config's folder
  std::string arch = "resnet50", pretrained;  // pretrained: torchvision safetensors
  int64_t size = 224;                         // network input (aligned crops of size x size)
  nn::NormKind norm = nn::NormKind::Batch;    // network.norm: batch | group
  bool landmark_input = false;                // network.landmarks: the crop's 68 landmarks also feed the last layer
  float landmark_noise_px = 0;   // network.landmark_noise: Gaussian noise (pixels) on that input in training
  objective::AlphaBounds alpha;  // network.alpha_min / alpha_max: the head's range of AU intensities ([0, inf))
  std::string train_manifest, val_manifest, train_split = "train", val_split = "val";
  bool align = true, skin_mask = true;
  int64_t batch = 30;
  uint64_t seed = 1;
  float weight_decay = 1e-4f, max_grad_norm = 10.0f;
  objective::ObjectiveOptions objective;
  int64_t log_every = 10, checkpoint_every = 500, keep = 3, validate_every = 500, validate_images = 64;
  std::vector<objective::Stage> stages;
  std::string hash;  // FNV-1a 64 of the file's bytes, hex
};

TrainConfig read_config(const std::string& path);

}  // namespace auface::train
