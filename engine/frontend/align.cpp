#include "frontend/align.h"

#include <algorithm>
#include <cmath>

#include "error.h"
#include "io/codec.h"

namespace auface::frontend {

Similarity Similarity::inverse() const {
  const double d = a * a + b * b;
  if (!(d > 0)) throw Error("similarity: the transform is singular");
  Similarity r;
  r.a = a / d;
  r.b = -b / d;
  r.tx = -(r.a * tx - r.b * ty);
  r.ty = -(r.b * tx + r.a * ty);
  return r;
}

double Similarity::scale() const { return std::hypot(a, b); }
double Similarity::angle() const { return std::atan2(b, a); }

std::vector<float> Similarity::map(const std::vector<float>& xy) const {
  std::vector<float> out(xy.size());
  for (size_t i = 0; i + 1 < xy.size(); i += 2) {
    const auto p = apply(xy[i], xy[i + 1]);
    out[i] = float(p[0]);
    out[i + 1] = float(p[1]);
  }
  return out;
}

float outer_eye_distance(const std::vector<float>& lm) {
  if (lm.size() < 92) return 0;
  return std::hypot(lm[90] - lm[72], lm[91] - lm[73]);
}

std::vector<double> crop_template(int64_t size) {
  static const double t[10] = {0.365, 0.38, 0.635, 0.38, 0.5, 0.53, 0.385, 0.65, 0.615, 0.65};
  std::vector<double> r(10);
  for (int i = 0; i < 10; ++i) r[size_t(i)] = t[i] * double(size);
  return r;
}

std::vector<double> five_points(const std::vector<float>& lm) {
  if (lm.size() != 136) throw InputError("alignment needs 68 landmarks (got " + std::to_string(lm.size() / 2) + ")");
  std::vector<double> p(10, 0.0);
  for (int i = 0; i < 6; ++i) {
    p[0] += lm[size_t(2 * (36 + i))] / 6.0, p[1] += lm[size_t(2 * (36 + i) + 1)] / 6.0;
    p[2] += lm[size_t(2 * (42 + i))] / 6.0, p[3] += lm[size_t(2 * (42 + i) + 1)] / 6.0;
  }
  const int rest[3] = {30, 48, 54};
  for (int j = 0; j < 3; ++j) {
    p[size_t(4 + 2 * j)] = lm[size_t(2 * rest[j])];
    p[size_t(5 + 2 * j)] = lm[size_t(2 * rest[j] + 1)];
  }
  return p;
}

// Closed form: centre both sets, then (a, b) = sum(f . t, f x t) / sum |f|^2.
Similarity fit_similarity(const std::vector<double>& from, const std::vector<double>& to) {
  const size_t n = from.size() / 2;
  if (n < 2 || to.size() != from.size())
    throw Error("fit_similarity: two point sets of the same size (>= 2) are needed");
  double fx = 0, fy = 0, tx = 0, ty = 0;
  for (size_t i = 0; i < n; ++i) fx += from[2 * i], fy += from[2 * i + 1], tx += to[2 * i], ty += to[2 * i + 1];
  fx /= double(n), fy /= double(n), tx /= double(n), ty /= double(n);
  double sa = 0, sb = 0, ss = 0;
  for (size_t i = 0; i < n; ++i) {
    const double x = from[2 * i] - fx, y = from[2 * i + 1] - fy, u = to[2 * i] - tx, v = to[2 * i + 1] - ty;
    sa += x * u + y * v;
    sb += x * v - y * u;
    ss += x * x + y * y;
  }
  if (!(ss > 1e-12)) throw InputError("alignment: the landmarks collapse to one point");
  Similarity s;
  s.a = sa / ss;
  s.b = sb / ss;
  s.tx = tx - (s.a * fx - s.b * fy);
  s.ty = ty - (s.b * fx + s.a * fy);
  return s;
}

Similarity crop_transform(const std::vector<float>& lm68, int64_t size) {
  for (float v : lm68)
    if (!std::isfinite(v)) throw InputError("alignment: a landmark coordinate is not finite");
  return fit_similarity(five_points(lm68), crop_template(size));
}

std::vector<float> pose_to_photo(const std::vector<float>& pose, const Similarity& U) {
  if (pose.size() != 6) throw Error("pose_to_photo: a pose has 6 values");
  const auto t = U.apply(pose[4], pose[5]);
  return {pose[0],     pose[1],    float(double(pose[2]) - U.angle()), float(double(pose[3]) * U.scale()),
          float(t[0]), float(t[1])};
}

std::vector<float> camera_through(const std::vector<float>& camera, const Similarity& T) {
  if (camera.empty()) return {};
  if (camera.size() != 3) throw Error("camera_through: a camera has 3 values");
  const auto pp = T.apply(camera[1], camera[2]);
  return {float(double(camera[0]) / T.scale()), float(pp[0]), float(pp[1])};
}

io::Image warp(const io::Image& src, const Similarity& T, int64_t width, int64_t height, const char* filter) {
  if (src.width <= 0 || src.height <= 0 || src.channels <= 0 || width <= 0 || height <= 0)
    throw Error("warp: empty image");
  // OpenImageIO's matrices act on row vectors: (x, y, 1) M = (x', y', 1).
  const float M[9] = {float(T.a), float(T.b), 0.0f, float(-T.b), float(T.a), 0.0f, float(T.tx), float(T.ty), 1.0f};
  io::Image r;
  io::codec::check(io::codec::api().warp(src, M, width, height, filter, r));
  for (float& v : r.pixels) v = std::clamp(v, 0.0f, 1.0f);
  return r;
}

}  // namespace auface::frontend
