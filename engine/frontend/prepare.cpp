#include "frontend/prepare.h"

#include <algorithm>
#include <cmath>

#include "error.h"
#include "frontend/skin.h"

namespace auface::frontend {

PreparedFace prepare_face(const io::Image& photo, const std::vector<float>& lm, const PrepareOptions& o) {
  if (lm.size() != 136) throw InputError("prepare: 68 landmarks are needed");
  PreparedFace f;
  f.eye_distance_px = outer_eye_distance(lm);
  // Landmarks that span no area (all equal, or on a line) give a crop of scale 0 or infinity.
  double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
  for (size_t i = 0; i < lm.size(); ++i) {
    lo[i % 2] = std::min(lo[i % 2], double(lm[i]));
    hi[i % 2] = std::max(hi[i % 2], double(lm[i]));
  }
  if (!(f.eye_distance_px >= 1.0f) || !(hi[0] - lo[0] >= 2.0) || !(hi[1] - lo[1] >= 2.0))
    throw InputError("the 68 landmarks are degenerate (they span " + std::to_string(hi[0] - lo[0]) + " x " +
                     std::to_string(hi[1] - lo[1]) + " px, outer eye corners " + std::to_string(f.eye_distance_px) +
                     " px apart): check the landmark file (iBUG 68-point order, photo pixels)");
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
