#include "frontend/draw.h"

#include <algorithm>
#include <cmath>

#include "error.h"

namespace auface::frontend {

namespace {
void put(io::Image& img, int64_t x, int64_t y, const Rgb& c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  float* p = &img.pixels[size_t(3 * (y * img.width + x))];
  p[0] = c[0], p[1] = c[1], p[2] = c[2];
}
}  // namespace

void draw_points(io::Image& img, const std::vector<float>& xy, float radius, const Rgb& colour) {
  const int64_t r = int64_t(std::ceil(radius));
  for (size_t i = 0; i + 1 < xy.size(); i += 2) {
    if (!std::isfinite(xy[i]) || !std::isfinite(xy[i + 1])) continue;
    const int64_t cx = int64_t(std::floor(xy[i])), cy = int64_t(std::floor(xy[i + 1]));
    for (int64_t y = cy - r; y <= cy + r; ++y)
      for (int64_t x = cx - r; x <= cx + r; ++x)
        if (std::hypot(double(x) + 0.5 - xy[i], double(y) + 0.5 - xy[i + 1]) <= radius) put(img, x, y, colour);
  }
}

void draw_box(io::Image& img, float x0, float y0, float x1, float y1, int width, const Rgb& colour) {
  const int64_t l = int64_t(std::floor(x0)), t = int64_t(std::floor(y0)), r = int64_t(std::ceil(x1)) - 1,
                b = int64_t(std::ceil(y1)) - 1;
  for (int w = 0; w < width; ++w) {
    for (int64_t x = l; x <= r; ++x) put(img, x, t + w, colour), put(img, x, b - w, colour);
    for (int64_t y = t; y <= b; ++y) put(img, l + w, y, colour), put(img, r - w, y, colour);
  }
}

void blend(io::Image& img, const io::Image& over, const std::vector<float>& alpha, float opacity, int64_t x0,
           int64_t y0) {
  if (x0 < 0 || y0 < 0 || x0 + over.width > img.width || y0 + over.height > img.height || over.channels != 3 ||
      img.channels != 3 || alpha.size() != size_t(over.width * over.height))
    throw Error("blend: the picture and its alpha map do not fit the image at (" + std::to_string(x0) + ", " +
                std::to_string(y0) + ")");
  for (int64_t y = 0; y < over.height; ++y)
    for (int64_t x = 0; x < over.width; ++x) {
      const size_t i = size_t(y * over.width + x), o = size_t((y0 + y) * img.width + x0 + x);
      const float a = std::clamp(alpha[i], 0.0f, 1.0f) * opacity;
      for (int c = 0; c < 3; ++c) img.pixels[3 * o + c] = img.pixels[3 * o + c] * (1 - a) + over.pixels[3 * i + c] * a;
    }
}

void dim(io::Image& img, float factor) {
  for (float& v : img.pixels) v *= factor;
}

}  // namespace auface::frontend
