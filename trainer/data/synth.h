#pragma once
// Synthetic training faces rendered with the project's own renderer (`auface synth`): random
// identities (beta ~ N(0, 1), albedo), AU activations drawn from prototype expressions (happy
// 6 + 12, surprise 1 + 2, anger 4 + 7 + 24, sadness 1 + 4 + 15, disgust 10 + 15 + 17, fear
// 1 + 2 + 4 + 7, contempt 14, neutral; sometimes one extra AU), random pose (yaw up to +-40
// degrees), SH light, gradient-and-noise backgrounds, blur, sensor noise and JPEG
// compression (SynthOptions). Writes images, .pts
// landmarks, ground-truth params, an AU label CSV with a share of unknown labels, and the
// manifest (trainer/data/dataset.h), which is written last. What it cannot show: docs/datasets.md.
#include <cstdint>
#include <string>

#include "model/face_model.h"
#include "vk/context.h"

namespace auface::data {

struct SynthOptions {
  int64_t subjects = 8, frames = 6, size = 224;
  uint64_t seed = 1;
  double unknown_share = 0.1;  // AU labels written as 9 (not coded)
  double val_share = 0.25;     // subjects whose rows get split "val"
  float max_yaw_deg = 40;
  // Image-space augmentations, each drawn per image: optical blur (Gaussian, sigma uniform in
  // [0.3, max_blur_px]) on a share of images, then sensor noise on all, then JPEG compression
  // (quality uniform in [jpeg_quality_min, 90]) on a share, whose files are written as .jpg.
  double blur_share = 0.3, jpeg_share = 0.3;
  double max_blur_px = 1.5;
  int jpeg_quality_min = 35;
};

struct SynthReport {
  int64_t images = 0, train = 0, val = 0;
  double seconds = 0;
  std::string manifest;
};

SynthReport synthesize(vk::Context& ctx, const model::FaceModel& m, const std::string& dir, const SynthOptions& o);

}  // namespace auface::data
