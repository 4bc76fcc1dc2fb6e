// Basel Face Model import with ICT's AU templates and masks carried over by correspondence.
//
// Correspondence (the paper uses non-rigid ICP; this is the landmark-driven version):
//  1. a similarity transform (Umeyama) maps the ICT model's 68 landmarks onto BFM's;
//  2. a thin-plate spline (kernel |r|, affine part) driven by the same 68 pairs warps the
//     whole ICT mesh onto the BFM mean;
//  3. each BFM vertex takes the closest point of the warped ICT surface (searched on the
//     triangles around the nearest ICT vertex) and interpolates the masks and the template
//     displacements there barycentrically; displacements are rotated and scaled by the
//     similarity. BFM vertices farther than 1 cm (in ICT units) from the ICT surface get
//     mask 0 and no template motion.
// The AU template weights (initial eta) are the least-squares fit of each transferred
// template by BFM's expression basis.
#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <limits>

#include "error.h"
#include "model/h5.h"
#include "model/import.h"

namespace auface::model {

namespace {

struct Pca {
  std::vector<float> mean;   // [3N]
  std::vector<float> basis;  // [K, N, 3], one standard deviation per mode
  int64_t modes = 0;
};

// Statismo layout: mean [3N], pcaBasis [3N, K] (orthonormal columns), pcaVariance [K].
Pca read_pca(const h5::File& f, const std::string& group, int64_t n_points, int keep, bool required) {
  Pca p;
  const std::string g = "/" + group + "/model/";
  if (!f.exists(g + "mean")) {
    if (required) throw InputError("'" + f.path() + "': missing '" + g + "mean' (not a BFM 2017/2019 file?)");
    return p;
  }
  h5::Dims dm, db;
  p.mean = f.read_f32(g + "mean", &dm);
  if (p.mean.size() != static_cast<size_t>(3 * n_points))
    throw InputError("'" + f.path() + "': " + g + "mean has " + std::to_string(p.mean.size()) +
                     " values, expected 3 x " + std::to_string(n_points));
  const auto basis = f.read_f32(g + "pcaBasis", &db);
  const auto var = f.read_f32(g + "pcaVariance");
  if (db.size() != 2 || db[0] != static_cast<uint64_t>(3 * n_points) || db[1] != var.size())
    throw InputError("'" + f.path() + "': " + g + "pcaBasis must be [3N, K] with K = size of pcaVariance");
  const int64_t K = static_cast<int64_t>(db[1]);
  p.modes = keep < 0 ? K : std::min<int64_t>(keep, K);
  // Columns of unit length are the orthonormal basis: scale by the standard deviation.
  // Otherwise the file already stores scaled modes (some exports do): keep them.
  double norm0 = 0;
  for (int64_t r = 0; r < 3 * n_points; ++r) norm0 += double(basis[r * K]) * basis[r * K];
  const bool orthonormal = K > 0 && std::abs(std::sqrt(norm0) - 1.0) < 1e-2;
  p.basis.resize(static_cast<size_t>(p.modes * 3 * n_points));
  for (int64_t k = 0; k < p.modes; ++k) {
    if (!(var[k] >= 0)) throw InputError("'" + f.path() + "': " + g + "pcaVariance has a negative or NaN value");
    const float s = orthonormal ? std::sqrt(var[k]) : 1.0f;
    for (int64_t r = 0; r < 3 * n_points; ++r) p.basis[k * 3 * n_points + r] = s * basis[r * K + k];
  }
  return p;
}

std::vector<uint32_t> read_index_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open landmark file '" + path + "'");
  std::vector<uint32_t> v;
  long x;
  while (in >> x) {
    if (x < 0) throw InputError("'" + path + "': negative vertex index " + std::to_string(x));
    v.push_back(static_cast<uint32_t>(x));
  }
  if (!in.eof()) throw InputError("'" + path + "': expected whitespace-separated vertex indices");
  if (v.size() != kLandmarks)
    throw InputError("'" + path + "' has " + std::to_string(v.size()) + " indices; expected 68 (iBUG order)");
  return v;
}

using Vec3 = Eigen::Vector3d;

Vec3 vertex(const std::vector<float>& p, uint32_t i) { return Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]); }

// Closest point on triangle (a, b, c) to q; returns barycentric weights.
Vec3 closest_on_triangle(const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c, Vec3& bary) {
  // Ericson, Real-Time Collision Detection, 5.1.5 (region tests).
  const Vec3 ab = b - a, ac = c - a, ap = q - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return bary = Vec3(1, 0, 0), a;
  const Vec3 bp = q - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bary = Vec3(0, 1, 0), b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return bary = Vec3(1 - v, v, 0), a + v * ab;
  }
  const Vec3 cp = q - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return bary = Vec3(0, 0, 1), c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return bary = Vec3(1 - w, 0, w), a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return bary = Vec3(0, 1 - w, w), b + w * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return bary = Vec3(1 - v - w, v, w), a + v * ab + w * ac;
}

// The BFM's own parts: mean (shape + expression mean), identity and expression PCA,
// triangles, colour (or the ICT-style albedo when the file has none), the given landmarks.
FaceModel read_bfm(const std::string& path, const BfmOptions& o, const std::vector<uint32_t>& bfm_lm) {
  h5::File f = h5::File::open(path);
  h5::Dims pd;
  const auto points = f.read_f32("/shape/representer/points", &pd);
  if (pd.size() != 2 || pd[0] != 3) throw InputError("'" + path + "': /shape/representer/points must be [3, N]");
  const int64_t N = static_cast<int64_t>(pd[1]);
  h5::Dims cd;
  const auto cells = f.read_u32("/shape/representer/cells", &cd);
  if (cd.size() != 2 || cd[0] != 3) throw InputError("'" + path + "': /shape/representer/cells must be [3, T]");
  for (uint32_t l : bfm_lm)
    if (l >= N)
      throw InputError("'" + o.landmarks + "': vertex " + std::to_string(l) + " is not below " + std::to_string(N));

  const Pca shape = read_pca(f, "shape", N, o.identity_modes, true);
  const Pca expr = read_pca(f, "expression", N, o.expression_modes, false);
  const Pca color = read_pca(f, "color", N, -1, false);

  FaceModel m;
  m.name = "Basel Face Model (" + path + ") with ICT-FaceKit AU templates";
  m.units = f.attr_string("/", "units", "mm");
  m.vertices = N;
  m.mean = shape.mean;
  if (!expr.mean.empty())
    for (size_t i = 0; i < m.mean.size(); ++i) m.mean[i] += expr.mean[i];
  m.id_basis = shape.basis;
  m.id_sigma.assign(static_cast<size_t>(shape.modes), 1.0f);
  m.exp_basis = expr.basis;
  for (int64_t k = 0; k < expr.modes; ++k) m.exp_names.push_back("bfm_expression_" + std::to_string(k));
  const int64_t T = static_cast<int64_t>(cd[1]);
  for (int64_t t = 0; t < T; ++t)
    for (int c = 0; c < 3; ++c) m.triangles.push_back(cells[c * T + t]);
  m.landmarks = bfm_lm;
  for (uint32_t v = 0; v < N; ++v) m.source_vertex.push_back(v);
  if (!color.mean.empty()) {
    m.albedo_mean = color.mean;
    m.albedo_basis = color.basis;
    m.albedo_kind = "bfm-color-pca";
  } else {
    AlbedoOptions a;
    build_albedo(m, a);
  }

  return m;
}

// ICT's mean face carried onto the BFM mean: a similarity (Umeyama) from ICT's landmarks to
// the BFM's, then a thin-plate spline (kernel |r|) from the mapped landmarks to the BFM's.
struct IctOnBfm {
  Eigen::Matrix3d sR;  // scale x rotation
  Vec3 tr;
  double scale;               // of the similarity: ICT units -> BFM units
  std::vector<float> warped;  // ICT's mean face after similarity + warp, [V_ict, 3]
};
IctOnBfm warp_ict_onto(const FaceModel& ict, const FaceModel& m, const std::vector<uint32_t>& bfm_lm) {
  Eigen::Matrix<double, 3, kLandmarks> P, Q;
  for (int i = 0; i < kLandmarks; ++i) {
    P.col(i) = vertex(ict.mean, ict.landmarks[i]);
    Q.col(i) = vertex(m.mean, bfm_lm[i]);
  }
  const Eigen::Matrix4d S = Eigen::umeyama(P, Q, true);
  const Eigen::Matrix3d sR = S.topLeftCorner<3, 3>();
  const Vec3 tr = S.topRightCorner<3, 1>();
  const double scale = std::cbrt(sR.determinant());
  // 2. Thin-plate spline (kernel |r|) from similarity-mapped ICT landmarks to BFM landmarks.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(kLandmarks + 4, kLandmarks + 4);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(kLandmarks + 4, 3);
  Eigen::Matrix<double, 3, kLandmarks> Ps;
  for (int i = 0; i < kLandmarks; ++i) Ps.col(i) = sR * P.col(i) + tr;
  for (int i = 0; i < kLandmarks; ++i) {
    for (int j = 0; j < kLandmarks; ++j) A(i, j) = (Ps.col(i) - Ps.col(j)).norm();
    A(i, kLandmarks) = 1;
    A.block<1, 3>(i, kLandmarks + 1) = Ps.col(i).transpose();
    A(kLandmarks, i) = 1;
    A.block<3, 1>(kLandmarks + 1, i) = Ps.col(i);
    rhs.row(i) = (Q.col(i) - Ps.col(i)).transpose();
  }
  A.diagonal().head(kLandmarks).array() += 1e-6 * scale;  // a little smoothing against duplicate landmarks
  const Eigen::MatrixXd coef = A.colPivHouseholderQr().solve(rhs);
  auto warp = [&](const Vec3& x) {
    Vec3 y = x + coef.row(kLandmarks).transpose() + coef.block<3, 3>(kLandmarks + 1, 0).transpose() * x;
    for (int j = 0; j < kLandmarks; ++j) y += (x - Ps.col(j)).norm() * coef.row(j).transpose();
    return y;
  };
  std::vector<float> warped(ict.mean.size());
  for (int64_t v = 0; v < ict.vertices; ++v) {
    const Vec3 y = warp(sR * vertex(ict.mean, static_cast<uint32_t>(v)) + tr);
    for (int c = 0; c < 3; ++c) warped[3 * v + c] = static_cast<float>(y[c]);
  }
  return IctOnBfm{sR, tr, scale, std::move(warped)};
}

// For each BFM vertex: the closest point on the warped ICT surface (near the nearest ICT
// vertex's triangles) and its barycentric blend of ICT's AU masks and templates; vertices
// farther than 1 ICT unit stay outside the face region with no AUs.
void transfer_aus(const FaceModel& ict, const IctOnBfm& map, FaceModel& m) {
  const int64_t N = m.vertices;
  const Eigen::Matrix3d& sR = map.sR;
  const double scale = map.scale;
  const std::vector<float>& warped = map.warped;
  std::vector<std::vector<uint32_t>> tris_of(static_cast<size_t>(ict.vertices));
  for (size_t t = 0; t < ict.triangles.size() / 3; ++t)
    for (int c = 0; c < 3; ++c) tris_of[ict.triangles[3 * t + c]].push_back(static_cast<uint32_t>(t));

  const int64_t K = ict.au_count();
  const double max_dist = 1.0 * scale;  // 1 ICT unit (cm) expressed in BFM units
  m.au_ids = ict.au_ids;
  m.au_names = ict.au_names;
  m.au_masks.assign(static_cast<size_t>(K * N), 0.0f);
  m.au_templates.assign(static_cast<size_t>(K * N * 3), 0.0f);
  for (int64_t v = 0; v < N; ++v) {
    const Vec3 q = vertex(m.mean, static_cast<uint32_t>(v));
    uint32_t nearest = 0;
    double best = std::numeric_limits<double>::infinity();
    for (int64_t u = 0; u < ict.vertices; ++u) {
      const double d = (vertex(warped, static_cast<uint32_t>(u)) - q).squaredNorm();
      if (d < best) best = d, nearest = static_cast<uint32_t>(u);
    }
    double best_tri = std::numeric_limits<double>::infinity();
    uint32_t tri = UINT32_MAX;
    Vec3 bary(1, 0, 0);
    for (uint32_t t : tris_of[nearest]) {
      Vec3 b;
      const Vec3 c =
          closest_on_triangle(q, vertex(warped, ict.triangles[3 * t]), vertex(warped, ict.triangles[3 * t + 1]),
                              vertex(warped, ict.triangles[3 * t + 2]), b);
      const double d = (c - q).norm();
      if (d < best_tri) best_tri = d, tri = t, bary = b;
    }
    if (tri == UINT32_MAX || best_tri > max_dist) continue;
    m.face_region.push_back(static_cast<uint32_t>(v));
    for (int64_t k = 0; k < K; ++k) {
      double w = 0;
      Vec3 d = Vec3::Zero();
      for (int c = 0; c < 3; ++c) {
        const uint32_t u = ict.triangles[3 * tri + c];
        w += bary[c] * ict.au_masks[k * ict.vertices + u];
        d += bary[c] * vertex(ict.au_templates, static_cast<uint32_t>(k * ict.vertices + u));
      }
      const Vec3 dm = sR * d;
      m.au_masks[k * N + v] = static_cast<float>(std::clamp(w, 0.0, 1.0));
      for (int c = 0; c < 3; ++c) m.au_templates[(k * N + v) * 3 + c] = static_cast<float>(dm[c]);
    }
  }
  m.template_neutral = m.mean;
  m.mask_threshold = ict.mask_threshold;
  m.mask_sigma = static_cast<float>(ict.mask_sigma * scale);
}

// Initial eta: least-squares fit of each template by the expression basis (ridge 1e-6).
void fit_template_weights(FaceModel& m) {
  const int64_t N = m.vertices, K = m.au_count(), M = m.expression_shapes();
  m.au_template_weights.assign(static_cast<size_t>(K * M), 0.0f);
  if (M > 0) {
    Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>> B(m.exp_basis.data(), 3 * N, M);
    const Eigen::MatrixXd Bd = B.cast<double>();
    Eigen::MatrixXd G = Bd.transpose() * Bd;
    G.diagonal().array() += 1e-6 * (G.trace() / M + 1e-12);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
    for (int64_t k = 0; k < K; ++k) {
      Eigen::Map<const Eigen::VectorXf> t(m.au_templates.data() + k * N * 3, 3 * N);
      const Eigen::VectorXd w = ldlt.solve(Bd.transpose() * t.cast<double>());
      for (int64_t j = 0; j < M; ++j) m.au_template_weights[k * M + j] = static_cast<float>(w[j]);
    }
  }
}

}  // namespace

FaceModel import_bfm(const std::string& path, const BfmOptions& o) {
  const FaceModel ict = load_model(o.ict_model);
  if (ict.au_count() == 0) throw InputError("'" + o.ict_model + "' has no AUs to transfer");
  const std::vector<uint32_t> bfm_lm = read_index_file(o.landmarks);
  FaceModel m = read_bfm(path, o, bfm_lm);
  const IctOnBfm w = warp_ict_onto(ict, m, bfm_lm);
  const double scale = w.scale;
  transfer_aus(ict, w, m);
  fit_template_weights(m);
  m.source = "Basel Face Model file " + path + "; AU templates and masks from " + o.ict_model + " (" + ict.source +
             ") by landmark similarity + thin-plate warp + closest point";
  m.license = "Basel Face Model: the licence you obtained it under (University of Basel); ICT-FaceKit parts: " +
              ict.license.substr(0, std::min<size_t>(ict.license.size(), 200));
  m.notes = "landmark-driven correspondence (68 landmarks), similarity scale " + std::to_string(scale);
  m.validate("BFM import of '" + path + "'");
  return m;
}

}  // namespace auface::model
