#include "fit/landmark_solver.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include <Eigen/Dense>

#include "error.h"
#include "model/contour.h"
#include "ops/assemble.h"

namespace auface::fit {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int64_t L = model::kLandmarks;

std::vector<double> to_double(const std::vector<float>& v) { return {v.begin(), v.end()}; }

// One photo's unknowns in the solver's order: pose (6), alpha (K), then the group's shared
// block: beta (N) and, when the focal length is refined, its log factor u (F = 1).
struct Layout {
  int64_t N, K, F;
  int64_t P() const { return ops::kPoseParams + K; }  // the per-photo block
  int64_t Z() const { return N + F; }                 // the shared block
};

class Solver {
 public:
  Solver(const model::FaceModel& m, const LandmarkProblem& p, int64_t B)
      : p_(p), B_(B), lay_{m.identity_modes(), m.au_count(), p.w_focal > 0 ? 1 : 0} {
    // The landmark rows of each photo (one set for all when the vertices are not per photo).
    const int64_t sets = p.vertices.empty() ? 1 : B;
    for (int64_t b = 0; b < sets; ++b) {
      const std::vector<uint32_t> rows =
          p.vertices.empty() ? m.landmarks
                             : std::vector<uint32_t>(p.vertices.begin() + b * L, p.vertices.begin() + (b + 1) * L);
      lm_.push_back(model::restrict_rows(m, rows));
      std::vector<model::FaceModel> one;
      for (int64_t i = 0; i < L; ++i) one.push_back(model::restrict_rows(lm_.back(), {uint32_t(i)}));
      vertex_models_.push_back(std::move(one));
    }
    const double wsum = std::accumulate(p.landmark_weights.begin(), p.landmark_weights.end(), 0.0);
    if (!(wsum > 0)) throw InputError("landmark solver: the landmark weights sum to zero");
    for (int64_t i = 0; i < L; ++i)
      sqrt_w_.push_back(std::sqrt(p.w_landmark / (double(B) * wsum) * p.landmark_weights[size_t(i)]));
  }

  // d S[i] / d (alpha, beta) for every landmark i of a photo with this eta: [L][3] rows of K + N.
  // The assembly is linear in beta and, for a fixed eta, in alpha; the rows come from the
  // reference backward with a unit gradient on one vertex coordinate.
  std::vector<MatrixXd> shape_jacobian(int64_t b, const std::vector<double>& eta) const {
    const int64_t N = lay_.N, K = lay_.K;
    std::vector<MatrixXd> J(size_t(L), MatrixXd(3, K + N));
    std::vector<double> gbeta, geta, galpha, alpha(size_t(K), 0.0);
    for (int64_t i = 0; i < L; ++i)
      for (int c = 0; c < 3; ++c) {
        std::vector<double> gS(3, 0.0);
        gS[size_t(c)] = 1;
        ops::ref::assemble_backward(vertex_models_[set(b)][size_t(i)], 1, eta, alpha, gS, gbeta, geta, galpha);
        for (int64_t k = 0; k < K; ++k) J[size_t(i)](c, k) = galpha[size_t(k)];
        for (int64_t n = 0; n < N; ++n) J[size_t(i)](c, K + n) = gbeta[size_t(n)];
      }
    return J;
  }

  // Residuals of one photo's landmarks (2 L) and, if J is given, their Jacobian in the order
  // pose, alpha, beta.
  VectorXd residuals(int64_t b, const render::FaceParams& q, const std::vector<MatrixXd>* dS, MatrixXd* J) const {
    const auto pose = to_double(q.pose), beta = to_double(q.beta), alpha = to_double(q.alpha), eta = to_double(q.eta);
    const std::vector<double> S = ops::ref::assemble_forward(lm_[set(b)], 1, beta, eta, alpha);
    const auto camera = to_double(q.camera);  // empty: weak perspective
    const std::vector<double> X = ops::ref::project_forward(1, L, pose, S, p_.center, camera);
    VectorXd r(2 * L);
    if (J) J->setZero(2 * L, lay_.P() + lay_.Z());
    std::vector<double> gS, gpose, gcam;
    for (int64_t i = 0; i < L; ++i)
      for (int a = 0; a < 2; ++a) {
        const double t = p_.targets[size_t((b * L + i) * 2 + a)];
        r(2 * i + a) = sqrt_w_[size_t(i)] * (X[size_t(3 * i + a)] - t);
        if (!J) continue;
        std::vector<double> gX(3, 0.0), Si(S.begin() + 3 * i, S.begin() + 3 * i + 3);
        gX[size_t(a)] = sqrt_w_[size_t(i)];
        ops::ref::project_backward(1, 1, pose, Si, gX, gS, gpose, p_.center, camera, lay_.F ? &gcam : nullptr);
        for (int j = 0; j < ops::kPoseParams; ++j) (*J)(2 * i + a, j) = gpose[size_t(j)];
        const Eigen::Vector3d g(gS[0], gS[1], gS[2]);
        J->row(2 * i + a).segment(ops::kPoseParams, lay_.K + lay_.N) = g.transpose() * (*dS)[size_t(i)];
        if (lay_.F) (*J)(2 * i + a, lay_.P() + lay_.N) = -camera[0] * gcam[0];  // d kappa / du = -kappa
      }
    return r;
  }

  double reg_beta_weight(int64_t group_size) const {
    // L_sp is w / B sum_b |beta_b|^2; a shared beta appears in every photo of the group.
    return p_.w_beta * double(group_size) / double(B_);
  }

  // Photo b's share of each term (a shared beta counts once per photo, as in the objective).
  LandmarkSolveReport photo_terms(int64_t b, const render::FaceParams& q) const {
    LandmarkSolveReport t;
    t.landmark = residuals(b, q, nullptr, nullptr).squaredNorm();
    for (float x : q.beta) t.sp_beta += p_.w_beta / double(B_) * double(x) * x;
    for (float x : q.alpha) t.sp_alpha += p_.w_alpha / double(B_) * double(x) * x;
    return t;
  }

  LandmarkSolveReport energy(const std::vector<render::FaceParams>& params) const {
    LandmarkSolveReport rep;
    for (int64_t b = 0; b < B_; ++b) {
      const LandmarkSolveReport t = photo_terms(b, params[size_t(b)]);
      rep.landmark += t.landmark, rep.sp_beta += t.sp_beta, rep.sp_alpha += t.sp_alpha;
    }
    return rep;
  }

  // The normal equations of one group: each photo's pose / alpha block (Hpp, gp) and its
  // coupling to the shared block (Hpb), and the shared block (Hbb, gb: beta, then the focal
  // factor).
  struct NormalEquations {
    std::vector<MatrixXd> Hpp, Hpb;
    std::vector<VectorXd> gp;
    MatrixXd Hbb;
    VectorXd gb;
  };

  // Normal equations of the linearised problem: H = J^T J, g = J^T r (half the gradient), the
  // L_sp terms included. Frozen unknowns (groups the stage does not train; alpha or beta held at
  // a bound by a gradient pointing outside: the active set) get a unit row and a zero step.
  void linearise_group(const std::vector<render::FaceParams>& cur, const std::vector<int64_t>& group,
                       const std::vector<std::vector<MatrixXd>>& dS, double u, double wb, double wa,
                       NormalEquations& ne) const {
    const int64_t N = lay_.N, K = lay_.K, P = lay_.P(), Z = lay_.Z(), G = int64_t(group.size());
    const VectorXd beta = Eigen::Map<const Eigen::VectorXf>(cur[0].beta.data(), N).cast<double>();
    VectorXd z(Z);  // the shared block's values, and its prior weights
    z << beta, VectorXd::Constant(lay_.F, u);
    VectorXd wz(Z);
    wz << VectorXd::Constant(N, wb), VectorXd::Constant(lay_.F, p_.w_focal);
    std::vector<MatrixXd> Js(static_cast<size_t>(G));
    std::vector<VectorXd> rs(static_cast<size_t>(G));
    VectorXd gb_full = wb * beta;
    for (int64_t j = 0; j < G; ++j) {
      rs[size_t(j)] = residuals(group[size_t(j)], cur[size_t(j)], &dS[size_t(j)], &Js[size_t(j)]);
      gb_full += Js[size_t(j)].middleCols(P, N).transpose() * rs[size_t(j)];
    }
    const auto held = [](double x, double g, double lo, double hi) { return (x <= lo && g > 0) || (x >= hi && g < 0); };
    std::vector<bool> beta_free(static_cast<size_t>(Z), true);  // the focal factor is always free
    for (int64_t n = 0; n < N; ++n)
      beta_free[size_t(n)] = p_.train_beta && !held(beta(n), gb_full(n), p_.beta_lower, p_.beta_upper);
    ne.Hbb = wz.asDiagonal();
    ne.gb = wz.cwiseProduct(z);
    for (int64_t j = 0; j < G; ++j) {
      const render::FaceParams& q = cur[size_t(j)];
      MatrixXd& J = Js[size_t(j)];
      const VectorXd& r = rs[size_t(j)];
      std::vector<bool> free(size_t(P), p_.train_pose);
      const VectorXd gq = J.leftCols(P).transpose() * r;
      for (int64_t k = 0; k < K; ++k) {
        const double a = q.alpha[size_t(k)];
        free[size_t(ops::kPoseParams + k)] =
            p_.train_alpha && !held(a, gq(ops::kPoseParams + k) + wa * a, p_.alpha_lower, p_.alpha_upper);
      }
      for (int64_t i = 0; i < P; ++i)
        if (!free[size_t(i)]) J.col(i).setZero();
      for (int64_t n = 0; n < Z; ++n)
        if (!beta_free[size_t(n)]) J.col(P + n).setZero();
      const auto Jp = J.leftCols(P), Jb = J.rightCols(Z);
      MatrixXd& H = ne.Hpp[size_t(j)];
      VectorXd& g = ne.gp[size_t(j)];
      H = Jp.transpose() * Jp;
      g = Jp.transpose() * r;
      ne.Hpb[size_t(j)] = Jp.transpose() * Jb;
      for (int64_t i = 0; i < P; ++i) {
        if (!free[size_t(i)]) {
          H(i, i) = 1, g(i) = 0;
        } else if (i >= ops::kPoseParams) {
          H(i, i) += wa;
          g(i) += wa * q.alpha[size_t(i - ops::kPoseParams)];
        }
      }
      ne.Hbb += Jb.transpose() * Jb;
      ne.gb += Jb.transpose() * r;
    }
    for (int64_t n = 0; n < Z; ++n)
      if (!beta_free[size_t(n)]) {
        ne.Hbb.row(n).setZero(), ne.Hbb.col(n).setZero();
        ne.Hbb(n, n) = 1, ne.gb(n) = 0;
      }
  }

  // The damped step with damping mu, each photo's pose / alpha block eliminated first (the
  // Schur complement onto beta): the group's trial parameters (focal factor not applied) and
  // the shared block's step db.
  std::vector<render::FaceParams> damped_step(const std::vector<render::FaceParams>& cur, const NormalEquations& ne,
                                              double mu, VectorXd& db) const {
    const int64_t N = lay_.N, K = lay_.K, P = lay_.P(), Z = lay_.Z(), G = int64_t(cur.size());
    MatrixXd S = ne.Hbb;
    S.diagonal() = S.diagonal() * (1 + mu) + VectorXd::Constant(Z, 1e-12);
    VectorXd s = ne.gb;
    std::vector<MatrixXd> A(static_cast<size_t>(G));
    std::vector<VectorXd> a(static_cast<size_t>(G));
    for (int64_t j = 0; j < G; ++j) {
      MatrixXd H = ne.Hpp[size_t(j)];
      H.diagonal() = H.diagonal() * (1 + mu) + VectorXd::Constant(P, 1e-12);
      const Eigen::LDLT<MatrixXd> F(H);
      A[size_t(j)] = F.solve(ne.Hpb[size_t(j)]);
      a[size_t(j)] = F.solve(ne.gp[size_t(j)]);
      S -= ne.Hpb[size_t(j)].transpose() * A[size_t(j)];
      s -= ne.Hpb[size_t(j)].transpose() * a[size_t(j)];
    }
    db = -S.ldlt().solve(s);
    std::vector<render::FaceParams> trial = cur;
    for (int64_t j = 0; j < G; ++j) {
      const VectorXd dp = -a[size_t(j)] - A[size_t(j)] * db;
      render::FaceParams& q = trial[size_t(j)];
      for (int i = 0; i < ops::kPoseParams; ++i) q.pose[size_t(i)] += float(dp(i));
      for (int64_t k = 0; k < K; ++k)
        q.alpha[size_t(k)] =
            float(std::clamp(double(q.alpha[size_t(k)]) + dp(ops::kPoseParams + k), p_.alpha_lower, p_.alpha_upper));
      for (int64_t n = 0; n < N; ++n)
        q.beta[size_t(n)] = float(std::clamp(double(q.beta[size_t(n)]) + db(n), p_.beta_lower, p_.beta_upper));
    }
    return trial;
  }

  // Levenberg-Marquardt on the photos of one group (one shared beta, or one photo); returns
  // the decrease of the objective after each accepted step.
  std::vector<double> solve_group(std::vector<render::FaceParams>& params, const std::vector<int64_t>& group,
                                  const LandmarkSolveOptions& o, int& iterations) const {
    const int64_t N = lay_.N, G = int64_t(group.size());
    // The group's photos, cur[j] = params[group[j]], written back at the end. A start outside
    // the bounds (a network's prediction, say) is projected onto them first: the steps are
    // clamped, so from outside no step could be compared with the start.
    std::vector<render::FaceParams> cur;
    for (int64_t b : group) cur.push_back(params[size_t(b)]);
    for (render::FaceParams& q : cur) {
      if (p_.train_alpha)
        for (float& a : q.alpha) a = float(std::clamp(double(a), p_.alpha_lower, p_.alpha_upper));
      if (p_.train_beta)
        for (float& x : q.beta) x = float(std::clamp(double(x), p_.beta_lower, p_.beta_upper));
    }
    std::vector<std::vector<MatrixXd>> dS;
    for (int64_t j = 0; j < G; ++j) dS.push_back(shape_jacobian(group[size_t(j)], to_double(cur[size_t(j)].eta)));
    const double wb = reg_beta_weight(G), wa = p_.w_alpha / double(B_);
    // The focal factor u of the group (0 at the start) and the cameras it scales.
    double u = 0;
    std::vector<float> kappa0;
    if (lay_.F)
      for (const render::FaceParams& q : cur) {
        if (render::is_weak_perspective(q))
          throw InputError("landmark solver: refining the focal length needs pinhole cameras to start from");
        kappa0.push_back(q.camera[0]);
      }
    const auto set_focal = [&](std::vector<render::FaceParams>& qs, double uu) {
      for (int64_t j = 0; j < G && lay_.F; ++j) qs[size_t(j)].camera[0] = float(kappa0[size_t(j)] * std::exp(-uu));
    };
    const auto group_energy = [&](const std::vector<render::FaceParams>& qs, double uu) {
      double e = p_.w_focal * uu * uu;
      for (int64_t j = 0; j < G; ++j) {
        const LandmarkSolveReport t = photo_terms(group[size_t(j)], qs[size_t(j)]);
        e += t.landmark + t.sp_beta + t.sp_alpha;
      }
      return e;
    };
    std::vector<double> decrease;
    double E = group_energy(cur, u), mu = 1e-4;
    NormalEquations ne{std::vector<MatrixXd>(static_cast<size_t>(G)), std::vector<MatrixXd>(static_cast<size_t>(G)),
                       std::vector<VectorXd>(static_cast<size_t>(G)), MatrixXd(), VectorXd()};
    bool linearise = true;
    for (int it = 0; it < o.max_iterations; ++it) {
      ++iterations;
      if (linearise) {
        linearise_group(cur, group, dS, u, wb, wa, ne);
        linearise = false;
      }
      VectorXd db;
      std::vector<render::FaceParams> trial = damped_step(cur, ne, mu, db);
      const double u_new = lay_.F ? u + db(N) : 0.0;
      set_focal(trial, u_new);
      const double E_new = group_energy(trial, u_new);
      if (std::isfinite(E_new) && E_new < E) {
        u = u_new;
        const double gain = (E - E_new) / E;
        decrease.push_back(E - E_new);
        cur = std::move(trial);
        E = E_new;
        mu = std::max(mu / 3, 1e-12);
        linearise = true;
        if (gain < o.relative_tolerance) break;
      } else {
        mu *= 4;  // too long a step: shorter, towards the gradient direction
        if (mu > 1e12) break;
      }
    }
    for (int64_t j = 0; j < G; ++j) params[size_t(group[size_t(j)])] = std::move(cur[size_t(j)]);
    return decrease;
  }

 private:
  size_t set(int64_t b) const { return lm_.size() == 1 ? 0 : size_t(b); }

  const LandmarkProblem& p_;
  int64_t B_;
  Layout lay_;
  std::vector<model::FaceModel> lm_;                          // per photo (or one): the 68 landmark rows
  std::vector<std::vector<model::FaceModel>> vertex_models_;  // per photo: each landmark row alone
  std::vector<double> sqrt_w_;
};

void check(const model::FaceModel& m, const LandmarkProblem& p, const std::vector<render::FaceParams>& params) {
  const size_t B = params.size();
  if (p.targets.size() != B * size_t(2 * L))
    throw InputError("landmark solver: " + std::to_string(B) + " photos need " + std::to_string(B * 2 * L) +
                     " target values (got " + std::to_string(p.targets.size()) + ")");
  if (p.landmark_weights.size() != size_t(L)) throw InputError("landmark solver: 68 landmark weights are needed");
  if (!p.vertices.empty() && p.vertices.size() != B * size_t(L))
    throw InputError("landmark solver: " + std::to_string(B) + " photos need " + std::to_string(B * L) +
                     " landmark vertices (got " + std::to_string(p.vertices.size()) + ")");
  for (uint32_t v : p.vertices)
    if (int64_t(v) >= m.vertices)
      throw InputError("landmark solver: landmark vertex " + std::to_string(v) + " is not in the model");
  for (float t : p.targets)
    if (!std::isfinite(t)) throw InputError("landmark solver: a target landmark is not finite");
  for (const auto& q : params)
    if (q.pose.size() != size_t(ops::kPoseParams) || q.beta.size() != size_t(m.identity_modes()) ||
        q.alpha.size() != size_t(m.au_count()) || q.eta.size() != size_t(m.au_count() * m.expression_shapes()))
      throw InputError("landmark solver: parameters do not match the model's sizes");
}

}  // namespace

LandmarkSolveReport landmark_energy(const model::FaceModel& m, const LandmarkProblem& p,
                                    const std::vector<render::FaceParams>& params) {
  check(m, p, params);
  return Solver(m, p, int64_t(params.size())).energy(params);
}

LandmarkSolveReport solve_landmarks(const model::FaceModel& m, const LandmarkProblem& p,
                                    std::vector<render::FaceParams>& params, const LandmarkSolveOptions& o) {
  check(m, p, params);
  const int64_t B = int64_t(params.size());
  const Solver solver(m, p, B);
  LandmarkSolveReport rep = solver.energy(params);
  rep.energy.push_back(rep.landmark + rep.sp_beta + rep.sp_alpha);
  // The groups are independent problems: the total falls by each group's decrease in turn.
  std::vector<std::vector<int64_t>> groups;
  if (p.share_identity && B > 1) {
    groups.emplace_back(static_cast<size_t>(B));
    std::iota(groups[0].begin(), groups[0].end(), 0);
  } else {
    for (int64_t b = 0; b < B; ++b) groups.push_back({b});
  }
  for (const auto& g : groups) {
    const float kappa0 = params[size_t(g[0])].camera.empty() ? 0.0f : params[size_t(g[0])].camera[0];
    for (double d : solver.solve_group(params, g, o, rep.iterations)) rep.energy.push_back(rep.energy.back() - d);
    if (p.w_focal > 0) {
      const double u = std::log(double(kappa0) / double(params[size_t(g[0])].camera[0]));
      rep.focal_prior += p.w_focal * u * u;
    }
  }
  const LandmarkSolveReport e = solver.energy(params);
  rep.landmark = e.landmark, rep.sp_beta = e.sp_beta, rep.sp_alpha = e.sp_alpha;
  return rep;
}

std::vector<uint32_t> detector_landmark_vertices(const model::FaceModel& m, const model::ContourLines& c,
                                                 const std::vector<render::FaceParams>& params,
                                                 const ops::Center& center) {
  // Only the lines' vertices are placed (they start with landmarks 0 and 16, which give the
  // outward direction), on the model restricted to them once for all photos.
  const std::vector<uint32_t> rows = c.vertices();
  const model::FaceModel r = model::restrict_rows(m, rows);
  std::vector<uint32_t> out;
  for (const render::FaceParams& q : params) {
    // The neutral face of this identity (no AU): an AU that widens the cheeks must not move its
    // own correspondences.
    const std::vector<double> S =
        ops::ref::assemble_forward(r, 1, to_double(q.beta), to_double(q.eta), std::vector<double>(q.alpha.size(), 0.0));
    const std::vector<double> X =
        ops::ref::project_forward(1, r.vertices, to_double(q.pose), S, center, to_double(q.camera));
    const auto one = model::place_detector_landmarks(m, c, [&](uint32_t v) {
      const size_t i = size_t(std::lower_bound(rows.begin(), rows.end(), v) - rows.begin());
      return std::array<double, 2>{X[3 * i], X[3 * i + 1]};
    });
    out.insert(out.end(), one.begin(), one.end());
  }
  return out;
}

}  // namespace auface::fit
