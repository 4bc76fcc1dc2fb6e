#pragma once
// Alignment and crop: a 2D similarity from a photo's 68 landmarks to a fixed 5-point
// template (eye centres, nose tip, mouth corners) in a size x size crop, the filtered
// resampling of the photo into that crop, and the maps back to the photo's frame.
//
// The template (fractions of the crop side, continuous pixels, y down): eye centres at
// (0.365, 0.38) and (0.635, 0.38), nose tip (0.5, 0.53), mouth corners (0.385, 0.65) and
// (0.615, 0.65). At 224 px the eyes are 60 px apart, and the face from brows to chin fills
// about the middle 60 % of the crop, as the fit's default pose places the mean face.
#include <array>
#include <vector>

#include "io/image.h"

namespace auface::frontend {

// x' = a x - b y + tx,  y' = b x + a y + ty  (scale sqrt(a^2 + b^2), angle atan2(b, a) with
// y down: positive turns clockwise on screen).
struct Similarity {
  double a = 1, b = 0, tx = 0, ty = 0;
  std::array<double, 2> apply(double x, double y) const { return {a * x - b * y + tx, b * x + a * y + ty}; }
  Similarity inverse() const;
  double scale() const;
  double angle() const;                                        // radians
  std::vector<float> map(const std::vector<float>& xy) const;  // [n, 2] points
};

// Distance between the outer eye corners (36, 45) of 68 landmarks, pixels (0 if fewer).
float outer_eye_distance(const std::vector<float>& lm68);

// The 5 template points for a crop of side `size` ([5, 2]).
std::vector<double> crop_template(int64_t size);
// The 5 points from 68 iBUG landmarks ([5, 2]): eye centres (36-41, 42-47), 30, 48, 54.
std::vector<double> five_points(const std::vector<float>& lm68);
// Least-squares similarity taking `from` onto `to` (both [n, 2], n >= 2).
Similarity fit_similarity(const std::vector<double>& from, const std::vector<double>& to);
// The photo -> crop transform for these landmarks.
Similarity crop_transform(const std::vector<float>& lm68, int64_t size);

// The fit's pose (pitch, yaw, roll, s, tx, ty; docs/render.md) found in a crop, expressed
// in the photo the crop came from: with crop_to_photo = (scale k, angle phi),
// roll' = roll - phi, s' = k s, (tx', ty') = crop_to_photo(tx, ty); pitch and yaw stay.
// Projecting with the result gives crop_to_photo of the crop's projection exactly.
std::vector<float> pose_to_photo(const std::vector<float>& pose, const Similarity& crop_to_photo);
// A camera (render::FaceParams::camera) of one frame seen in another: kappa' = kappa / k,
// principal point' = T(principal point), for T of scale k. A scaled, rotated and shifted
// pinhole image is the image of the same pinhole with those intrinsics, so with
// pose_to_photo this maps a crop's projection onto the photo exactly. Empty stays empty.
std::vector<float> camera_through(const std::vector<float>& camera, const Similarity& T);

// dst(p) = src(T^-1 p), width x height, through OpenImageIO's filtered warp (the filter
// footprint follows the transform's scale, so a large photo is low-passed before it is
// sampled); outside the source is black. Any channel count. `filter` is an OpenImageIO
// filter name: lanczos3 for photos, triangle for masks and renders (no ringing at edges).
io::Image warp(const io::Image& src, const Similarity& T, int64_t width, int64_t height,
               const char* filter = "lanczos3");

}  // namespace auface::frontend
