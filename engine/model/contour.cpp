#include "model/contour.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "error.h"

namespace auface::model {

std::vector<uint32_t> ContourLines::vertices() const {
  std::vector<uint32_t> v;
  for (const auto& l : lines) v.insert(v.end(), l.begin(), l.end());
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

ContourLines contour_lines(const FaceModel& m) {
  if (m.landmarks.size() != size_t(kLandmarks)) throw InputError("contour lines: the model has no 68 landmarks");
  const double unit = 1.0 / mm_per_unit(m);  // model units per millimetre
  const double bin = 2.5 * unit, band = 3.0 * unit;
  const auto at = [&](uint32_t v, int c) { return double(m.mean[size_t(3 * v + c)]); };
  ContourLines out;
  for (int j = 0; j < kContourLandmarks; ++j) {
    const uint32_t lv = m.landmarks[size_t(j)];
    std::vector<uint32_t> line{lv};
    const double x0 = at(lv, 0), y0 = at(lv, 1), z0 = at(lv, 2), ax0 = std::abs(x0);
    if (j != 8 && ax0 > 2 * bin) {
      // Per bin of |x| (bin 0 holds the landmark itself), the vertex nearest the plane y = y0.
      std::map<int, std::pair<double, uint32_t>> best;
      for (int64_t v = 0; v < m.vertices; ++v) {
        const double x = at(uint32_t(v), 0), dy = std::abs(at(uint32_t(v), 1) - y0);
        if (x * x0 <= 0 || std::abs(x) > ax0 || std::abs(x) < 0.6 * ax0 || dy > band || at(uint32_t(v), 2) < z0)
          continue;
        const int k = int(std::floor((ax0 - std::abs(x)) / bin));
        if (k == 0) continue;
        auto it = best.find(k);
        if (it == best.end() || dy < it->second.first) best[k] = {dy, uint32_t(v)};
      }
      for (const auto& [k, e] : best) line.push_back(e.second);  // outside in
    }
    out.lines.push_back(std::move(line));
  }
  return out;
}

std::vector<uint32_t> place_detector_landmarks(const FaceModel& m, const ContourLines& c,
                                               const std::function<std::array<double, 2>(uint32_t)>& image_xy) {
  if (c.lines.size() != size_t(kContourLandmarks) || m.landmarks.size() != size_t(kLandmarks))
    throw InputError("place_detector_landmarks: contour lines and 68 model landmarks are needed");
  std::vector<uint32_t> out = m.landmarks;
  const auto a = image_xy(m.landmarks[0]), b = image_xy(m.landmarks[16]);
  double dx = b[0] - a[0], dy = b[1] - a[1];
  const double n = std::hypot(dx, dy);
  if (!(n > 0)) return out;  // a degenerate pose: keep the anatomical vertices
  dx /= n, dy /= n;
  for (int j = 0; j < kContourLandmarks; ++j) {
    const auto& line = c.lines[size_t(j)];
    const double sgn = j > 8 ? 1.0 : -1.0;
    double best = -INFINITY;
    for (uint32_t v : line) {
      const auto p = image_xy(v);
      const double o = sgn * (p[0] * dx + p[1] * dy);
      if (o > best) best = o, out[size_t(j)] = v;
    }
  }
  return out;
}

FaceModel restrict_rows(const FaceModel& m, const std::vector<uint32_t>& rows) {
  const int64_t V = m.vertices, N = m.identity_modes(), M = m.expression_shapes(), K = m.au_count(),
                R = int64_t(rows.size());
  FaceModel r;
  r.units = m.units;
  r.vertices = R;
  r.id_sigma = m.id_sigma;
  r.exp_names = m.exp_names;
  r.au_ids = m.au_ids;
  r.mean.resize(size_t(R * 3));
  r.id_basis.resize(size_t(N * R * 3));
  r.exp_basis.resize(size_t(M * R * 3));
  r.au_masks.resize(size_t(K * R));
  for (int64_t i = 0; i < R; ++i) {
    const int64_t v = rows[size_t(i)];
    if (v >= V) throw InputError("restrict_rows: vertex " + std::to_string(v) + " is not in the model");
    for (int c = 0; c < 3; ++c) {
      r.mean[size_t(3 * i + c)] = m.mean[size_t(3 * v + c)];
      for (int64_t n = 0; n < N; ++n) r.id_basis[size_t((n * R + i) * 3 + c)] = m.id_basis[size_t((n * V + v) * 3 + c)];
      for (int64_t e = 0; e < M; ++e)
        r.exp_basis[size_t((e * R + i) * 3 + c)] = m.exp_basis[size_t((e * V + v) * 3 + c)];
    }
    for (int64_t k = 0; k < K; ++k) r.au_masks[size_t(k * R + i)] = m.au_masks[size_t(k * V + v)];
  }
  return r;
}

}  // namespace auface::model
