// Scoring on the CPU (engine/eval): NoW's protocol at the sizes the issue names, a 6,000-point
// cropped scan against a 30k-triangle predicted surface. Timed with the host clock (no GPU).
#include <chrono>
#include <cmath>

#include "eval/geometry.h"
#include "eval/surface.h"
#include "harness.h"

namespace auface::bench {

namespace {

// A face-sized height field (mm) of n x n vertices, 2 (n - 1)^2 triangles.
eval::Mesh height_field(int n, double half) {
  eval::Mesh m;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = -half + 2 * half * i / (n - 1), y = -half + 2 * half * j / (n - 1);
      m.v.insert(m.v.end(),
                 {x, y,
                  40 * std::exp(-(x * x + y * y) / 3000) + 18 * std::exp(-(x * x + (y + 5) * (y + 5)) / 120) -
                      6 * std::exp(-((x - 30) * (x - 30) + (y - 25) * (y - 25)) / 150) + 0.002 * x * y});
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = uint32_t(j * n + i);
      m.f.insert(m.f.end(), {a, a + 1, a + uint32_t(n) + 1, a, a + uint32_t(n) + 1, a + uint32_t(n)});
    }
  return m;
}

std::vector<double> landmarks(const eval::Mesh& m, int n, double half) {
  const double xy[7][2] = {{-45, 25}, {-15, 25}, {15, 25}, {45, 25}, {0, -10}, {-25, -35}, {25, -35}};
  std::vector<double> l;
  for (const auto& p : xy) {
    const int i = int(std::lround((p[0] + half) / (2 * half) * (n - 1))),
              j = int(std::lround((p[1] + half) / (2 * half) * (n - 1)));
    l.insert(l.end(), &m.v[size_t(j * n + i) * 3], &m.v[size_t(j * n + i) * 3] + 3);
  }
  return l;
}

template <typename F>
Stats time_ns(const Config& cfg, F f) {
  for (int i = 0; i < cfg.warmup; ++i) f();
  std::vector<double> ns;
  for (int i = 0; i < cfg.reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ns.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
  }
  return stats_of(ns);
}

std::vector<Result> eval_now_bench(vk::Context&, const Config& cfg) {
  const int np = cfg.quick ? 41 : 123;  // prediction: 2 (n - 1)^2 = 29,768 triangles
  const int ns = cfg.quick ? 31 : 78;   // scan: cropped to about 6,000 of its n^2 points
  const eval::Mesh pred = height_field(np, 60), scan = height_field(ns, 60);
  const auto pl = landmarks(pred, np, 60), sl = landmarks(scan, ns, 60);
  const eval::SurfaceIndex index(pred);
  // Verified: the index against brute force on sampled scan points; the protocol scores two
  // samplings of one surface close to 0 (the distance is only the sampling's curvature gap).
  for (size_t i = 0; i < scan.v.size(); i += 3 * 37) {
    const eval::Closest a = index.closest(&scan.v[i]), b = index.brute_force(&scan.v[i]);
    require(a.distance == b.distance, "eval_now: the index disagrees with brute force");
  }
  const eval::ScoreResult once = eval::score(pred, pl, scan, sl, {});
  const eval::Summary s = eval::summarise(once.distances_mm);
  require(s.mean < 0.05, "eval_now: a surface against a resampling of itself scores " + std::to_string(s.mean) + " mm");

  std::vector<Result> out;
  {
    Result r;
    r.kernel = "eval_closest";
    r.sizes = {{"points", once.points.size() / 3}, {"triangles", pred.triangle_count()}};
    r.wall_ns = time_ns(cfg, [&] {
      double sum = 0;
      for (size_t i = 0; i < once.points.size(); i += 3) sum += index.closest(&once.points[i]).distance;
      require(std::isfinite(sum), "eval_closest: non-finite");
    });
    r.gpu_ns = r.wall_ns;
    r.metric = "ms";
    r.metric_value = r.wall_ns.median * 1e-6;
    r.verified = true;
    r.check = "every 37th point vs brute force (exact equality), one thread";
    out.push_back(r);
  }
  {
    Result r;
    r.kernel = "eval_now";
    r.sizes = {
        {"points", once.points.size() / 3}, {"triangles", pred.triangle_count()}, {"iterations", once.iterations}};
    r.wall_ns = time_ns(cfg, [&] { eval::score(pred, pl, scan, sl, {}); });
    r.gpu_ns = r.wall_ns;
    r.metric = "ms";
    r.metric_value = r.wall_ns.median * 1e-6;
    r.verified = true;
    r.check = "resampled surface scores " + std::to_string(s.mean) +
              " mm mean; index build + crop + landmarks + refinement + distances";
    out.push_back(r);
  }
  return out;
}

}  // namespace

const std::vector<Benchmark>& eval_benchmarks() {
  static const std::vector<Benchmark> all = {
      {"eval_now",
       "NoW scoring on the CPU: ~6,000 scan points against ~30k triangles (closest points; the whole protocol)",
       eval_now_bench},
  };
  return all;
}

}  // namespace auface::bench
