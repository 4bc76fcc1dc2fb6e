#include "eval/geometry.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Logging.h>
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <numeric>
#include <thread>

#include "error.h"
#include "eval/surface.h"

namespace auface::eval {

namespace {

// Runs fn(i) for i in [0, n) over the machine's cores; each i writes only its own outputs,
// so the result does not depend on the thread count.
template <typename F>
void parallel_for(int64_t n, F fn) {
  const int64_t threads = std::clamp<int64_t>(int64_t(std::thread::hardware_concurrency()), 1, 16);
  if (n < 2048 || threads == 1) {
    for (int64_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::vector<std::thread> pool;
  for (int64_t w = 0; w < threads; ++w)
    pool.emplace_back([&, w] {
      for (int64_t i = n * w / threads; i < n * (w + 1) / threads; ++i) fn(i);
    });
  for (auto& t : pool) t.join();
}

double rms_landmarks(const Similarity& a, const std::vector<double>& src, const std::vector<double>& dst) {
  double se = 0;
  for (size_t i = 0; i < src.size() / 3; ++i) {
    const auto q = a.apply(&src[i * 3]);
    for (int d = 0; d < 3; ++d) se += (q[size_t(d)] - dst[i * 3 + size_t(d)]) * (q[size_t(d)] - dst[i * 3 + size_t(d)]);
  }
  return std::sqrt(se / double(src.size() / 3));
}

Mesh transformed(const Mesh& m, const Similarity& a) {
  Mesh out = m;
  for (int64_t i = 0; i < m.vertex_count(); ++i) {
    const auto q = a.apply(&m.v[size_t(i) * 3]);
    std::copy(q.begin(), q.end(), out.v.begin() + i * 3);
  }
  return out;
}

void check_landmarks(const std::vector<double>& l, const char* what) {
  if (l.size() != 21) throw InputError(std::string(what) + ": expected 7 landmarks (x y z each)");
  double spread = 0;
  for (int i = 1; i < 7; ++i)
    for (int d = 0; d < 3; ++d) spread = std::max(spread, std::abs(l[size_t(i * 3 + d)] - l[size_t(d)]));
  if (!(spread > 0)) throw InputError(std::string(what) + ": the 7 landmarks coincide");
}

// NoW's refinement: the similarity A (prediction -> scan) that minimises the sum over scan
// points p_i of d(p_i, A(S))^2, the squared distance to the predicted surface. Gauss-Newton on
// the point-to-plane linearisation of each distance (closest point c_i, its triangle's normal
// n_i), over a similarity step about the points' centroid (rotation, translation, log scale),
// with step halving so that the true energy never rises. Converges quadratically where the
// surfaces match, where alternating closest points with Umeyama crawls (measured: 1e-2 mm
// left after 100 iterations on tests/test_eval.cpp's face-like surface; this: < 1e-6).
Similarity refine_now(const SurfaceIndex& surface, const std::vector<double>& pts, int max_iterations,
                      int* iterations) {
  const int64_t P = int64_t(pts.size() / 3);
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (int64_t i = 0; i < P; ++i) g += Eigen::Vector3d(&pts[size_t(i) * 3]);
  g /= double(P);
  struct Hit {
    Eigen::Vector3d c, n;  // closest point and normal, scan frame
    double d2;
  };
  std::vector<Hit> hits(static_cast<size_t>(P));
  auto evaluate = [&](const Similarity& a) {
    parallel_for(P, [&](int64_t i) {
      const auto q = a.inverse(&pts[size_t(i) * 3]);  // the scan point in the prediction's frame
      const Closest c = surface.closest(q.data());
      const auto cs = a.apply(c.point.data());
      const auto nt = surface.normal(c.triangle);
      Hit& h = hits[size_t(i)];
      h.c = Eigen::Vector3d(cs[0], cs[1], cs[2]);
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(a.R.data());
      h.n = R * Eigen::Vector3d(nt[0], nt[1], nt[2]);
      h.d2 = a.s * a.s * c.distance * c.distance;
    });
    double e = 0;
    for (const Hit& h : hits) e += h.d2;
    return e / double(P);
  };
  Similarity a;  // the prediction is already in the scan's frame (landmark similarity)
  double energy = evaluate(a);
  *iterations = 0;
  for (int it = 0; it < max_iterations && energy > 0; ++it) {
    Eigen::Matrix<double, 7, 7> JtJ = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> Jtr = Eigen::Matrix<double, 7, 1>::Zero();
    for (int64_t i = 0; i < P; ++i) {
      const Hit& h = hits[size_t(i)];
      const Eigen::Vector3d u = h.c - g;
      const double r = h.n.dot(Eigen::Vector3d(&pts[size_t(i) * 3]) - h.c);
      Eigen::Matrix<double, 7, 1> J;
      J << u.cross(h.n), h.n, h.n.dot(u);  // d(moved point along n) / d(omega, tau, sigma)
      JtJ += J * J.transpose();
      Jtr += J * r;
    }
    const Eigen::Matrix<double, 7, 1> x =
        (JtJ + 1e-12 * JtJ.diagonal().maxCoeff() * Eigen::Matrix<double, 7, 7>::Identity()).ldlt().solve(Jtr);
    bool improved = false;
    for (double step = 1; step > 1e-4; step *= 0.5) {
      const Eigen::Vector3d w = step * x.head<3>(), tau = step * x.segment<3>(3);
      const double sigma = step * x[6];
      Similarity d;
      d.s = std::exp(sigma);
      const double angle = w.norm();
      const Eigen::Matrix3d Rw =
          angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
      const Eigen::Vector3d t = g + tau - d.s * Rw * g;  // d(x) = s Rw (x - g) + g + tau
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) d.R[size_t(r * 3 + c)] = Rw(r, c);
        d.t[size_t(r)] = t[r];
      }
      const Similarity trial = a.then(d);
      const double e = evaluate(trial);
      if (e < energy) {
        improved = true;
        *iterations = it + 1;
        const double gain = energy - e;
        a = trial;
        energy = e;
        if (gain <= 1e-14 * e) it = max_iterations;  // converged
        break;
      }
    }
    if (!improved) break;
  }
  return a;
}

std::vector<double> vertex_normals(const Mesh& m) {
  std::vector<double> n(m.v.size(), 0.0);
  for (int64_t t = 0; t < m.triangle_count(); ++t) {
    const uint32_t* f = &m.f[size_t(t) * 3];
    const Eigen::Vector3d a(&m.v[f[0] * 3]), b(&m.v[f[1] * 3]), c(&m.v[f[2] * 3]);
    const Eigen::Vector3d w = (b - a).cross(c - a);  // area-weighted
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) n[f[k] * 3 + uint32_t(d)] += w[d];
  }
  for (size_t i = 0; i < n.size(); i += 3) {
    const double l = std::sqrt(n[i] * n[i] + n[i + 1] * n[i + 1] + n[i + 2] * n[i + 2]);
    for (int d = 0; d < 3; ++d) n[i + size_t(d)] = l > 0 ? n[i + size_t(d)] / l : 0.0;
  }
  return n;
}

}  // namespace

std::array<double, 3> Similarity::apply(const double* p) const {
  std::array<double, 3> q{};
  for (int r = 0; r < 3; ++r)
    q[size_t(r)] =
        s * (R[size_t(r * 3)] * p[0] + R[size_t(r * 3 + 1)] * p[1] + R[size_t(r * 3 + 2)] * p[2]) + t[size_t(r)];
  return q;
}

std::array<double, 3> Similarity::inverse(const double* p) const {
  const double d[3] = {p[0] - t[0], p[1] - t[1], p[2] - t[2]};
  std::array<double, 3> q{};
  for (int c = 0; c < 3; ++c)
    q[size_t(c)] = (R[size_t(c)] * d[0] + R[size_t(3 + c)] * d[1] + R[size_t(6 + c)] * d[2]) / s;
  return q;
}

Similarity Similarity::then(const Similarity& next) const {
  Similarity out;
  out.s = next.s * s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double v = 0;
      for (int k = 0; k < 3; ++k) v += next.R[size_t(r * 3 + k)] * R[size_t(k * 3 + c)];
      out.R[size_t(r * 3 + c)] = v;
    }
  out.t = next.apply(t.data());
  return out;
}

Similarity procrustes(const double* src, const double* dst, int64_t n) {
  if (n < 3) throw InputError("procrustes: needs at least 3 point pairs");
  const Eigen::Map<const Eigen::Matrix<double, 3, Eigen::Dynamic>> S(src, 3, n), D(dst, 3, n);
  const Eigen::Matrix4d T = Eigen::umeyama(S, D, true);
  Similarity a;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  a.s = std::cbrt(sR.determinant());
  if (!(a.s > 0) || !std::isfinite(a.s))
    throw InputError("procrustes: degenerate point sets (all points coincide or are collinear)");
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a.R[size_t(r * 3 + c)] = sR(r, c) / a.s;
    a.t[size_t(r)] = T(r, 3);
  }
  return a;
}

Sphere now_crop(const std::vector<double>& l) {
  check_landmarks(l, "NoW crop");
  const Eigen::Vector3d outer_r(&l[0]), inner_r(&l[3]), inner_l(&l[6]), outer_l(&l[9]), nose(&l[12]);
  const Eigen::Vector3d bridge = (inner_r + inner_l) / 2;
  const Eigen::Vector3d centre = nose + 0.3 * (bridge - nose);
  Sphere s;
  s.centre = {centre.x(), centre.y(), centre.z()};
  s.radius = 1.4 * ((outer_r - outer_l).norm() + (bridge - nose).norm()) / 2;
  return s;
}

const char* protocol_name(Protocol p) { return p == Protocol::Now ? "now" : "bu3dfe"; }

ScoreResult score(const Mesh& prediction, const std::vector<double>& pl, const Mesh& scan,
                  const std::vector<double>& sl, const ScoreOptions& o) {
  check_landmarks(pl, "prediction landmarks");
  check_landmarks(sl, "scan landmarks");
  if (prediction.triangle_count() == 0) throw InputError("the prediction has no triangles (a surface is needed)");
  if (!(o.unit_to_mm > 0) || !std::isfinite(o.unit_to_mm)) throw InputError("unit_to_mm must be a positive number");
  ScoreResult r;
  const Sphere crop = now_crop(sl);
  for (int64_t i = 0; i < scan.vertex_count(); ++i) {
    const double* p = &scan.v[size_t(i) * 3];
    const double dx = p[0] - crop.centre[0], dy = p[1] - crop.centre[1], dz = p[2] - crop.centre[2];
    if (dx * dx + dy * dy + dz * dz <= crop.radius * crop.radius) r.points.insert(r.points.end(), p, p + 3);
  }
  const int64_t P = int64_t(r.points.size() / 3);
  if (P < 3)
    throw InputError("only " + std::to_string(P) + " scan points lie within the NoW crop (" +
                     std::to_string(crop.radius) +
                     " scan units around the nose): are the scan's landmarks in its frame and order?");

  r.landmark_alignment = procrustes(pl.data(), sl.data(), 7);
  const Mesh moved = transformed(prediction, r.landmark_alignment);
  const SurfaceIndex surface(moved);
  r.distances_mm.resize(size_t(P));

  if (o.protocol == Protocol::Now) {
    const Similarity refine = refine_now(surface, r.points, o.max_iterations, &r.iterations);
    r.alignment = r.landmark_alignment.then(refine);
    parallel_for(P, [&](int64_t i) {
      const auto q = refine.inverse(&r.points[size_t(i) * 3]);
      r.distances_mm[size_t(i)] = refine.s * surface.closest(q.data()).distance * o.unit_to_mm;
    });
  } else {
    namespace reg = open3d::pipelines::registration;
    open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
    open3d::geometry::PointCloud source, target;
    for (int64_t i = 0; i < P; ++i) source.points_.emplace_back(&r.points[size_t(i) * 3]);
    const std::vector<double> n = vertex_normals(moved);
    for (int64_t i = 0; i < moved.vertex_count(); ++i) {
      target.points_.emplace_back(&moved.v[size_t(i) * 3]);
      target.normals_.emplace_back(&n[size_t(i) * 3]);
    }
    const reg::RegistrationResult icp = reg::RegistrationICP(
        source, target, o.icp_max_distance_mm / o.unit_to_mm, Eigen::Matrix4d::Identity(),
        reg::TransformationEstimationPointToPlane(), reg::ICPConvergenceCriteria(1e-9, 1e-9, o.max_iterations));
    r.icp_fitness = icp.fitness_;
    r.iterations = o.max_iterations;
    // ICP moves the scan onto the prediction; the prediction's motion onto the scan is its inverse.
    const Eigen::Matrix4d inv = icp.transformation_.inverse();
    Similarity rigid;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) rigid.R[size_t(a * 3 + b)] = inv(a, b);
      rigid.t[size_t(a)] = inv(a, 3);
    }
    r.alignment = r.landmark_alignment.then(rigid);
    parallel_for(P, [&](int64_t i) {
      const auto q = rigid.inverse(&r.points[size_t(i) * 3]);
      const Closest c = surface.closest(q.data());
      const auto nn = surface.normal(c.triangle);
      const double e = (q[0] - c.point[0]) * nn[0] + (q[1] - c.point[1]) * nn[1] + (q[2] - c.point[2]) * nn[2];
      r.distances_mm[size_t(i)] = std::abs(e) * o.unit_to_mm;
    });
  }
  r.aligned = transformed(prediction, r.alignment).v;
  r.landmark_rmse_mm = rms_landmarks(r.alignment, pl, sl) * o.unit_to_mm;
  return r;
}

std::string aligned_stem(const std::string& name) {
  std::string s;
  for (char c : name) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.') ? c : '_';
  return s;
}

Summary summarise(std::vector<double> d) {
  Summary s;
  s.n = int64_t(d.size());
  if (d.empty()) return s;
  s.mean = std::accumulate(d.begin(), d.end(), 0.0) / double(d.size());
  double v = 0;
  for (double x : d) v += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(v / double(d.size()));
  std::sort(d.begin(), d.end());
  const size_t h = d.size() / 2;
  s.median = d.size() % 2 ? d[h] : 0.5 * (d[h - 1] + d[h]);
  return s;
}

std::vector<double> cumulative_percent(const std::vector<double>& d, double max_mm, double step_mm) {
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> out;
  const int steps = int(std::lround(max_mm / step_mm));
  for (int k = 0; k <= steps; ++k) {
    const double x = step_mm * k;
    const auto n = std::upper_bound(sorted.begin(), sorted.end(), x) - sorted.begin();
    out.push_back(sorted.empty() ? 0.0 : 100.0 * double(n) / double(sorted.size()));
  }
  return out;
}

}  // namespace auface::eval
