#pragma once
// Pictures for people to check results with: points, boxes, and blending a render over a
// photo. Host-side, on io::Image (RGB).
#include <array>
#include <vector>

#include "io/image.h"

namespace auface::frontend {

using Rgb = std::array<float, 3>;
// Filled discs of `radius` pixels at the points ([n, 2], continuous pixels).
void draw_points(io::Image& img, const std::vector<float>& xy, float radius, const Rgb& colour);
// A rectangle outline [x0, x1) x [y0, y1), `width` pixels wide.
void draw_box(io::Image& img, float x0, float y0, float x1, float y1, int width, const Rgb& colour);
// img = img (1 - opacity a) + over (opacity a) per pixel, a from `alpha` ([H, W] in [0, 1]).
void blend(io::Image& img, const io::Image& over, const std::vector<float>& alpha, float opacity, int64_t x0 = 0,
           int64_t y0 = 0);
// Pixels times `factor` (dimming a photo behind a shape picture).
void dim(io::Image& img, float factor);

}  // namespace auface::frontend
