#include "frontend/prepare.h"

#include <cmath>

#include "error.h"
#include "frontend/skin.h"

namespace auface::frontend {

PreparedFace prepare_face(const io::Image& photo, const std::vector<float>& lm, const PrepareOptions& o) {
  if (lm.size() != 136) throw InputError("prepare: 68 landmarks are needed");
  PreparedFace f;
  f.eye_distance_px = outer_eye_distance(lm);
  if (f.eye_distance_px < kTinyFaceEyeDistance)
    f.warnings.push_back("tiny face: " + std::to_string(int(std::lround(f.eye_distance_px))) +
                         " px between the outer eye corners (under " + std::to_string(int(kTinyFaceEyeDistance)) +
                         "); expect coarse landmarks and shape");
  if (o.align) {
    f.to_crop = crop_transform(lm, o.size);
    f.crop = warp(photo, f.to_crop, o.size, o.size);
  } else {
    f.crop = photo;  // identity transform
  }
  f.to_photo = f.to_crop.inverse();
  f.landmarks = f.to_crop.map(lm);
  if (o.skin_mask)
    f.mask = skin_mask(f.crop, f.landmarks);
  else
    f.mask.assign(size_t(f.crop.width * f.crop.height), 1.0f);
  return f;
}

}  // namespace auface::frontend
