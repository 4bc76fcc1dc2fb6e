#pragma once
// A trained regressor at inference: checkpoint -> network (evaluation mode) -> face head ->
// FaceParams, loaded once and recorded once, for any number of prepared faces in batches of B
// (the last one padded). What `auface reconstruct` runs, and the benchmarks with it.
#include <cstdint>
#include <string>
#include <vector>

#include "frontend/prepare.h"
#include "model/face_model.h"
#include "nn/resnet.h"
#include "objective/head.h"
#include "render/face_params.h"
#include "train/checkpoint_info.h"
#include "vk/recorder.h"

namespace auface::train {

class Predictor {
 public:
  // The checkpoint's run (`info`, read_checkpoint_info) says the network's input size, norm and
  // landmark input; m must be the face model the head decodes into. Throws InputError when the
  // weights do not fit that network.
  Predictor(vk::Context& ctx, const model::FaceModel& m, const std::string& checkpoint, const CheckpointInfo& info,
            int64_t batch);
  // The coefficients of each face (crops of size() pixels and their 68 landmarks), in order.
  std::vector<render::FaceParams> predict(const std::vector<const frontend::PreparedFace*>& faces);
  int64_t size() const { return size_; }
  int64_t batch() const { return B_; }
  const objective::AlphaBounds& alpha_bounds() const { return head_.alpha_bounds(); }  // of the AU intensities
  // Faces per second of predict() so far (uploads, the network and the decode).
  double images_per_s() const;

 private:
  int64_t size_, B_;
  objective::FaceHead head_;
  nn::ResNet net_;
  vk::Recorder rec_;
  std::vector<float> lm_reference_;  // the landmark input's reference (networks with one)
  double seconds_ = 0;
  size_t images_ = 0;
};

}  // namespace auface::train
