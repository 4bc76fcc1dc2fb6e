#include "frontend/skin.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>

#include "error.h"

namespace auface::frontend {

namespace {

constexpr double kLumaInflation = 4.0;  // variance factor on Y
constexpr double kRefitD2 = 9.0, kFullD2 = 8.0, kZeroD2 = 16.0;
constexpr int kRefits = 3;

std::array<double, 3> ycbcr(const float* p) {
  const double y = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
  return {y, 0.564 * (p[2] - y), 0.713 * (p[0] - y)};
}

std::vector<float> polygon(const std::vector<float>& lm, std::initializer_list<std::pair<int, int>> runs) {
  std::vector<float> poly;
  for (auto [from, to] : runs) {
    const int step = to >= from ? 1 : -1;
    for (int i = from;; i += step) {
      poly.push_back(lm[size_t(2 * i)]);
      poly.push_back(lm[size_t(2 * i + 1)]);
      if (i == to) break;
    }
  }
  return poly;
}

double mahalanobis2(const SkinModel& m, const std::array<double, 3>& c) {
  const double d[3] = {c[0] - m.mean[0], c[1] - m.mean[1], c[2] - m.mean[2]};
  double s = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s += d[i] * m.inv_cov[3 * i + j] * d[j];
  return s;
}

}  // namespace

bool inside_polygon(const std::vector<float>& poly, double x, double y) {
  const size_t n = poly.size() / 2;
  bool in = false;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const double xi = poly[2 * i], yi = poly[2 * i + 1], xj = poly[2 * j], yj = poly[2 * j + 1];
    if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) in = !in;
  }
  return in;
}

SkinModel fit_skin_model(const io::Image& img, const std::vector<float>& lm) {
  if (lm.size() != 136) throw InputError("skin mask: 68 landmarks are needed");
  const auto outline = polygon(lm, {{0, 16}, {26, 17}});
  const auto eye_r = polygon(lm, {{36, 41}}), eye_l = polygon(lm, {{42, 47}}), mouth = polygon(lm, {{60, 67}});
  float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
  for (size_t i = 0; i + 1 < outline.size(); i += 2) {
    x0 = std::min(x0, outline[i]), x1 = std::max(x1, outline[i]);
    y0 = std::min(y0, outline[i + 1]), y1 = std::max(y1, outline[i + 1]);
  }
  std::vector<std::array<double, 3>> samples;
  for (int64_t y = std::max<int64_t>(0, int64_t(y0)); y < std::min<int64_t>(img.height, int64_t(y1) + 1); ++y)
    for (int64_t x = std::max<int64_t>(0, int64_t(x0)); x < std::min<int64_t>(img.width, int64_t(x1) + 1); ++x) {
      const double cx = double(x) + 0.5, cy = double(y) + 0.5;
      if (!inside_polygon(outline, cx, cy) || inside_polygon(eye_r, cx, cy) || inside_polygon(eye_l, cx, cy) ||
          inside_polygon(mouth, cx, cy))
        continue;
      samples.push_back(ycbcr(&img.pixels[size_t(3 * (y * img.width + x))]));
    }
  if (samples.size() < 50)
    throw InputError("skin mask: the face outline covers " + std::to_string(samples.size()) +
                     " pixels of the image; at least 50 are needed (is the face inside the image?)");
  SkinModel m;
  std::vector<char> use(samples.size(), 1);  // the first fit uses every sample
  for (int it = 0; it <= kRefits; ++it) {
    if (it > 0)
      for (size_t i = 0; i < samples.size(); ++i) use[i] = mahalanobis2(m, samples[i]) < kRefitD2;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int64_t n = 0;
    for (size_t i = 0; i < samples.size(); ++i)
      if (use[i]) mean += Eigen::Vector3d(samples[i][0], samples[i][1], samples[i][2]), ++n;
    if (n < 20) break;  // keep the previous fit
    mean /= double(n);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < samples.size(); ++i)
      if (use[i]) {
        const Eigen::Vector3d d = Eigen::Vector3d(samples[i][0], samples[i][1], samples[i][2]) - mean;
        cov += d * d.transpose();
      }
    cov /= double(n);
    cov.row(0) *= std::sqrt(kLumaInflation);
    cov.col(0) *= std::sqrt(kLumaInflation);
    cov += Eigen::Matrix3d::Identity() * 1e-6;  // flat-colour regions stay invertible
    const Eigen::Matrix3d inv = cov.inverse();
    for (int i = 0; i < 3; ++i) {
      m.mean[i] = mean[i];
      for (int j = 0; j < 3; ++j) m.inv_cov[3 * i + j] = inv(i, j);
    }
    m.samples = n;
  }
  return m;
}

std::vector<float> skin_mask(const io::Image& img, const SkinModel& m) {
  std::vector<float> mask(size_t(img.width * img.height));
  for (size_t i = 0; i < mask.size(); ++i) {
    const double d2 = mahalanobis2(m, ycbcr(&img.pixels[3 * i]));
    mask[i] = float(std::clamp((kZeroD2 - d2) / (kZeroD2 - kFullD2), 0.0, 1.0));
  }
  return mask;
}

std::vector<float> skin_mask(const io::Image& img, const std::vector<float>& lm68) {
  return skin_mask(img, fit_skin_model(img, lm68));
}

}  // namespace auface::frontend
