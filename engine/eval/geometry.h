#pragma once
// Geometry scoring as the field does it (docs/evaluation.md):
//  - NoW (Sanyal et al., RingNet; the public now_evaluation scripts): crop the scan to a
//    sphere around the nose, similarity-align the prediction's 7 landmarks to the scan's,
//    refine a similarity (scale, rotation, translation of the prediction) that minimises the
//    squared scan-to-surface distances, then the unsigned distance of every cropped scan
//    point to the predicted surface;
//  - BU-3DFE as the paper states it (after FML): the same crop and landmark similarity, then
//    Open3D's point-to-plane ICP (rigid), then the vertex-to-plane error of every scan point.
// Distances are in the scan's unit times unit_to_mm; everything is double precision and
// deterministic (the same inputs give bit-identical results, whatever the thread count).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "eval/mesh_io.h"

namespace auface::eval {

struct Similarity {
  double s = 1;
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major rotation
  std::array<double, 3> t{0, 0, 0};
  std::array<double, 3> apply(const double* p) const;
  std::array<double, 3> inverse(const double* p) const;
  Similarity then(const Similarity& next) const;  // next(this(p))
};
// The similarity with s R src_i + t closest to dst_i in least squares (Umeyama; rotations
// only, no reflection). src, dst [n, 3], n >= 3 non-collinear.
Similarity procrustes(const double* src, const double* dst, int64_t n);

// NoW's face crop: centre = nose bottom + 0.3 (mid inner eye corners - nose bottom), radius =
// 1.4 * (outer-eye distance + nose length) / 2; landmarks in NoW's order (see mesh_io.h).
struct Sphere {
  std::array<double, 3> centre{};
  double radius = 0;
};
Sphere now_crop(const std::vector<double>& landmarks7);

enum class Protocol { Now, Bu3dfe };
const char* protocol_name(Protocol p);

struct ScoreOptions {
  Protocol protocol = Protocol::Now;
  double unit_to_mm = 1;            // scan unit -> mm
  int max_iterations = 100;         // of the refinement (NoW) or ICP (BU-3DFE)
  double icp_max_distance_mm = 10;  // BU-3DFE: Open3D ICP's correspondence distance
};

struct ScoreResult {
  std::vector<double> points;        // the cropped scan points [P, 3], scan frame and unit
  std::vector<double> distances_mm;  // [P]
  Similarity landmark_alignment;     // prediction -> scan from the 7 landmarks
  Similarity alignment;              // prediction -> scan, final
  std::vector<double> aligned;       // the prediction's vertices under `alignment` [V, 3]
  double landmark_rmse_mm = 0;       // the 7 landmarks under `alignment`
  int iterations = 0;
  double icp_fitness = -1;  // BU-3DFE: Open3D's inlier fraction
};

ScoreResult score(const Mesh& prediction, const std::vector<double>& prediction_landmarks7, const Mesh& scan,
                  const std::vector<double>& scan_landmarks7, const ScoreOptions& o);

// The file name `eval geometry --save-aligned` gives a pair's pictures: its name with every
// character other than letters, digits, '-' and '.' as '_' ("subject/expr/img" ->
// "subject_expr_img"); `auface report` finds them by it.
std::string aligned_stem(const std::string& name);

struct Summary {
  int64_t n = 0;
  double median = 0, mean = 0, std = 0;  // std: population (numpy's default, as NoW prints)
};
Summary summarise(std::vector<double> d);
// Percentage of distances <= x for x = 0, step, ..., max_mm.
std::vector<double> cumulative_percent(const std::vector<double>& d, double max_mm, double step_mm);

}  // namespace auface::eval
