#pragma once
// From a photo and one face's 68 landmarks to what the fit takes: the aligned crop, its
// landmarks, its skin mask, and the transform back to the photo (frontend/align.h).
#include <string>
#include <vector>

#include "frontend/align.h"
#include "io/image.h"

namespace auface::frontend {

struct PreparedFace {
  io::Image crop;                     // size x size, RGB
  std::vector<float> landmarks;       // [68, 2] in the crop
  std::vector<float> mask;            // [size, size] skin mask in [0, 1] (all 1 without one)
  Similarity to_crop, to_photo;       // photo -> crop and back
  float eye_distance_px = 0;          // outer eye corners in the photo
  std::vector<std::string> warnings;  // e.g. a tiny face
};

struct PrepareOptions {
  int64_t size = 224;     // crop side
  bool align = true;      // false: the photo is used as it is (it must be size x size already)
  bool skin_mask = true;  // false: every pixel counts in the photometric loss
};

// Faces under this many pixels between the outer eye corners get a warning.
constexpr float kTinyFaceEyeDistance = 40.0f;

PreparedFace prepare_face(const io::Image& photo, const std::vector<float>& landmarks, const PrepareOptions& o);

}  // namespace auface::frontend
