#include "fit/fitter.h"

#include <chrono>
#include <cmath>

#include "fit/landmark_solver.h"
#include "ops/losses.h"
#include "ops/reduce.h"
#include "vk/context.h"

namespace auface::fit {

namespace {

ops::RasterOptions raster_for(const std::vector<io::Image>& photos) {
  if (photos.empty()) throw InputError("fit: no images");
  ops::RasterOptions o;
  o.width = photos[0].width;
  o.height = photos[0].height;
  for (const auto& p : photos)
    if (p.width != o.width || p.height != o.height)
      throw InputError("fit: all photos must have the same size (got " + std::to_string(p.width) + "x" +
                       std::to_string(p.height) + " and " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                       ")");
  return o;
}

void check_bounds(const FitOptions& o) {
  if (!(o.alpha_lower <= o.alpha_upper)) throw InputError("fit: the bounds of alpha are empty (lower > upper or NaN)");
  if (!(o.focal_log_sigma >= 0)) throw InputError("fit: the focal length's prior width must be >= 0");
  if (!(o.beta_bound > 0)) throw InputError("fit: the bound on beta must be > 0 (standard deviations)");
}

}  // namespace

std::vector<float> initial_pose(const model::FaceModel& m, const ops::Center& c, const std::vector<float>& lm) {
  double sx = 0, sy = 0, tx = 0, ty = 0;
  const int n = model::kLandmarks;
  for (int i = 0; i < n; ++i) {
    sx += m.mean[3 * m.landmarks[i]] - c[0];
    sy += -(m.mean[3 * m.landmarks[i] + 1] - c[1]);
    tx += lm[2 * i];
    ty += lm[2 * i + 1];
  }
  sx /= n, sy /= n, tx /= n, ty /= n;
  double num = 0, den = 0;
  for (int i = 0; i < n; ++i) {
    const double px = m.mean[3 * m.landmarks[i]] - c[0] - sx, py = -(m.mean[3 * m.landmarks[i] + 1] - c[1]) - sy;
    num += px * (lm[2 * i] - tx) + py * (lm[2 * i + 1] - ty);
    den += px * px + py * py;
  }
  const double s = num / std::max(den, 1e-12);
  return {0, 0, 0, float(s), float(tx - s * sx), float(ty - s * sy)};
}

std::string gauss_newton_refusal(const objective::Stage& s) {
  for (int t = 0; t < objective::kTerms; ++t) {
    const objective::Term term = objective::Term(t);
    if (s.weights[term] > 0 && term != objective::Term::Landmark && term != objective::Term::SparseBeta &&
        term != objective::Term::SparseAlpha)
      return "stage '" + s.name +
             "': the gauss-newton solver takes the landmark and L_sp (beta, alpha) terms only, not '" +
             objective::term_name(term) + "' (use the adam solver)";
  }
  if (s.trains(render::Group::Eta))
    return "stage '" + s.name + "': the gauss-newton solver does not fit eta (use the adam solver)";
  return {};
}

std::vector<objective::Stage> fit_stages(const FitOptions& o) {
  using render::Group;
  objective::LossWeights w;
  w[objective::Term::Landmark] = o.w_landmark;
  w[objective::Term::SparseBeta] = o.w_beta;
  w[objective::Term::SparseAlpha] = o.w_alpha;
  w[objective::Term::AuLabel] = o.w_au_label;
  w[objective::Term::AuCorr] = o.w_au_corr;
  w[objective::Term::Deformation] = o.w_deformation;
  w[objective::Term::Identity] =
      o.share_identity ? 0.0f : o.w_identity;  // one shared beta is consistent by construction
  // The landmark stage is a MAP estimate of the identity: with landmark noise sigma (pixels,
  // per coordinate) and the unit-variance prior on beta, the posterior's weight on |beta|^2 is
  // sigma^2 w_landmark / 68 in this objective's units (docs/fit.md). w_beta stays the floor.
  // Alpha's prior (alpha_prior_sigma) is read the same way, in both stages.
  if (!(o.landmark_sigma_px >= 0)) throw InputError("fit: the landmark noise sigma must be >= 0 pixels");
  if (!(o.alpha_prior_sigma >= 0)) throw InputError("fit: the AU prior's sigma must be >= 0");
  const double sigma2 = double(o.landmark_sigma_px) * o.landmark_sigma_px;
  const double noise_weight = sigma2 * o.w_landmark / double(model::kLandmarks);
  if (o.alpha_prior_sigma > 0)
    w[objective::Term::SparseAlpha] =
        std::max(o.w_alpha, float(noise_weight / (double(o.alpha_prior_sigma) * o.alpha_prior_sigma)));
  objective::Stage lm{"landmarks", w, {Group::Pose, Group::Beta, Group::Alpha}, o.landmark_steps, o.lr, 0.05f};
  if (o.fit_eta) lm.train.push_back(Group::Eta);
  objective::Stage photo = lm;
  lm.weights[objective::Term::SparseBeta] = std::max(o.w_beta, float(noise_weight));
  const std::string unfit = gauss_newton_refusal(lm);
  if (o.landmark_solver == LandmarkSolver::GaussNewton && !unfit.empty()) throw InputError("fit: " + unfit);
  lm.solver = o.landmark_solver == LandmarkSolver::Adam || !unfit.empty() ? "adam" : "gauss-newton";
  if (o.focal_log_sigma > 0 && lm.solver != "gauss-newton")
    throw InputError("fit: refining the focal length needs the gauss-newton landmark stage (" +
                     (unfit.empty() ? std::string("drop --landmark-solver adam") : unfit) + ")");
  photo.name = "photometric";
  photo.weights[objective::Term::Image] = o.w_photo;
  photo.weights[objective::Term::SparseDelta] = o.w_delta;
  photo.weights[objective::Term::Temporal] = o.w_temporal;
  photo.train.insert(photo.train.end(), {Group::Delta, Group::Gamma});
  photo.steps = o.photo_steps;
  return {lm, photo};
}

const std::map<std::string, LandmarkSolver>& landmark_solver_names() {
  static const std::map<std::string, LandmarkSolver> names{
      {"auto", LandmarkSolver::Auto}, {"gauss-newton", LandmarkSolver::GaussNewton}, {"adam", LandmarkSolver::Adam}};
  return names;
}

const std::map<std::string, LandmarkEmbedding>& landmark_embedding_names() {
  static const std::map<std::string, LandmarkEmbedding> names{{"model", LandmarkEmbedding::Model},
                                                              {"detector", LandmarkEmbedding::Detector}};
  return names;
}

objective::ObjectiveOptions objective_options(const FitOptions& o) { return o.objective; }

FaceFitter::FaceFitter(vk::Context& ctx, const model::FaceModel& m, const std::vector<io::Image>& photos,
                       const std::vector<std::vector<float>>& landmarks, std::vector<float> skin_mask)
    : ctx_(ctx),
      B_(static_cast<int64_t>(photos.size())),
      objective_(ctx, m, std::max<int64_t>(1, B_), raster_for(photos)),
      opt_(ctx, objective_.layout().size, 0, nn::AdamWOptions{0.01f, 0.9f, 0.999f, 1e-8f, 0.0f, 0.0f}) {
  if (landmarks.size() != photos.size()) throw InputError("fit: one landmark file per image is needed");
  const int64_t B = B_, H = photos[0].height, W = photos[0].width, L = model::kLandmarks;
  render::FaceRenderer& r = objective_.renderer();
  std::vector<float> rgb, lms;
  for (int64_t b = 0; b < B; ++b) {
    if (photos[b].channels != 3) throw InputError("fit: images must be RGB (3 channels)");
    rgb.insert(rgb.end(), photos[b].pixels.begin(), photos[b].pixels.end());
    if (landmarks[b].size() != size_t(2 * L)) throw InputError("fit: every image needs 68 landmarks");
    lms.insert(lms.end(), landmarks[b].begin(), landmarks[b].end());
    render::FaceParams p = render::default_params(m, std::max(H, W));
    p.pose = initial_pose(m, r.center(), landmarks[b]);
    r.set_params(b, p);
  }
  if (skin_mask.empty()) skin_mask.assign(size_t(B * H * W), 1.0f);
  if (skin_mask.size() != size_t(B * H * W))
    throw InputError("fit: the skin mask needs " + std::to_string(B * H * W) + " values (images x height x width)");
  objective_.images().upload(rgb);
  objective_.skin_mask().upload(skin_mask);
  objective_.landmarks().upload(lms);
  const auto& l = objective_.layout();
  grad_ = Tensor::empty(ctx, {l.size}, DType::f32, "coefficient gradient");
  grad_.fill(0.0f);  // the padding between groups stays zero
  g_ = render::Coefficients::views(grad_, l, "d ");
  gbeta_shared_ = Tensor::empty(ctx, {1, l.N}, DType::f32, "gbeta (shared identity)");
  geta_shared_ = Tensor::empty(ctx, {1, l.K, l.M}, DType::f32, "geta (shared identity)");
  // Per-parameter learning-rate multipliers for the pose: steps of about 1 % of the scale and
  // 0.2 % of the image size per unit learning rate.
  cameras_.assign(size_t(B), {});  // weak perspective until set_cameras
  const float s0 = initial_pose(m, r.center(), landmarks[0])[3];
  pose_lr_pattern_ = {1, 1, 1, 0.5f * s0, 0.2f * float(W), 0.2f * float(H)};
  contour_ = model::contour_lines(m);
}

void FaceFitter::set_start(const std::vector<render::FaceParams>& params) {
  if (int64_t(params.size()) != B_) throw InputError("fit: one starting parameter set per photo is needed");
  for (int64_t b = 0; b < B_; ++b) {
    render::FaceParams p = params[size_t(b)];
    p.camera = cameras_[size_t(b)];
    objective_.renderer().set_params(b, p);
  }
  pose_lr_pattern_[3] = 0.5f * params[0].pose[3];
}

void FaceFitter::set_cameras(const std::vector<std::vector<float>>& cameras) {
  if (int64_t(cameras.size()) != B_) throw InputError("fit: one camera per photo is needed");
  cameras_ = cameras;
  for (int64_t b = 0; b < B_; ++b) objective_.renderer().set_camera(b, cameras_[size_t(b)]);
}

void FaceFitter::prepare(const FitOptions& o, const objective::Stage& s) {
  objective_.set_options(objective_options(o));
  // A stage that renders but does not train eta assembles from the AU blendshapes of its eta.
  if (s.weights[objective::Term::Image] > 0 && !s.trains(render::Group::Eta))
    objective_.freeze_eta(objective_.renderer().coefficients());
  else
    objective_.unfreeze_eta();
  if (s.weights[objective::Term::AuLabel] > 0) {
    const int64_t K = objective_.model().au_count();
    if (o.au_labels.size() != size_t(B_ * K))
      throw InputError("fit: AU labels need " + std::to_string(B_) + " x " + std::to_string(K) +
                       " values (images x AUs)");
    objective_.au_labels().upload(o.au_labels);
  }
  check_bounds(o);
  // One rule per element of the coefficient buffer: groups the stage does not train are frozen.
  using render::Group;
  const auto& l = objective_.layout();
  std::vector<nn::ElementRule> rules(size_t(l.size), nn::ElementRule{0.0f});
  for (int gi = 0; gi < render::kGroups; ++gi) {
    const Group g = Group(gi);
    if (!s.trains(g)) continue;
    const int64_t w = l.width_of(g);
    for (int64_t i = 0; i < l.B * w; ++i) {
      nn::ElementRule& e = rules[size_t(l.offset_of(g) + i)];
      e.lr_scale = g == Group::Pose ? pose_lr_pattern_[size_t(i % w)] : 1.0f;  // radians, pixels per model unit, pixels
      if (g == Group::Alpha) e.lower = o.alpha_lower, e.upper = o.alpha_upper;
      if (g == Group::Beta) e.lower = -o.beta_bound, e.upper = o.beta_bound;
    }
  }
  opt_.set_rules(rules);
  opt_.reset();  // each stage starts its own Adam moments
  opt_.set_lr(s.lr_at(0));
}

void FaceFitter::record_step(vk::Recorder& rec, const objective::Stage& s, const FitOptions& o) {
  render::FaceRenderer& r = objective_.renderer();
  objective_.record(rec, r.coefficients(), g_, s.weights);
  // The subject's parameters (beta; eta with fit_eta) shared by all photos: the photos'
  // gradients summed in order and given to every row, so the rows (equal at the start, with
  // equal moments) take the same steps and stay bit-identical.
  if (o.share_identity && B_ > 1) {
    const auto share = [&](const Tensor& grad, const Tensor& sum) {
      ops::sum_rows(rec, grad, B_, sum, "fit/shared " + grad.name());
      for (int64_t b = 0; b < B_; ++b) rec.copy(sum, grad.slice(b, b + 1));
    };
    share(g_.beta, gbeta_shared_);
    if (s.trains(render::Group::Eta)) share(g_.eta, geta_shared_);
  }
  opt_.record(rec, r.coefficient_buffer(), grad_);
}

std::vector<render::FaceParams> FaceFitter::current_params() {
  render::FaceRenderer& r = objective_.renderer();
  const auto dl = [](const Tensor& x) { return x.download<float>(); };
  const auto pose = dl(r.pose), beta = dl(r.beta), alpha = dl(r.alpha), eta = dl(r.eta), delta = dl(r.delta),
             gamma = dl(r.gamma);
  const auto& l = objective_.layout();
  std::vector<render::FaceParams> out;
  for (int64_t b = 0; b < B_; ++b) {
    auto row = [&](const std::vector<float>& v, int64_t n) {
      return std::vector<float>(v.begin() + b * n, v.begin() + (b + 1) * n);
    };
    out.push_back(render::FaceParams{row(pose, ops::kPoseParams), row(beta, l.N), row(alpha, l.K), row(eta, l.K * l.M),
                                     row(delta, l.A), row(gamma, render::kLightParams), cameras_[size_t(b)]});
  }
  return out;
}

// The landmark stage on the CPU (trainer/fit/landmark_solver.h): same terms, same parameters.
int FaceFitter::run_gauss_newton(const FitOptions& o, const objective::Stage& s, FitReport& rep) {
  if (const std::string why = gauss_newton_refusal(s); !why.empty()) throw InputError(why);
  check_bounds(o);
  LandmarkProblem p;
  p.targets = objective_.landmarks().download<float>();
  p.landmark_weights = ops::landmark_weights(o.objective.landmark_weights);
  p.center = objective_.renderer().center();
  p.w_landmark = s.weights[objective::Term::Landmark];
  p.w_beta = s.weights[objective::Term::SparseBeta];
  p.w_alpha = s.weights[objective::Term::SparseAlpha];
  p.alpha_lower = o.alpha_lower;
  p.alpha_upper = o.alpha_upper;
  p.beta_lower = -o.beta_bound, p.beta_upper = o.beta_bound;
  p.share_identity = o.share_identity;
  p.train_pose = s.trains(render::Group::Pose);
  p.train_beta = s.trains(render::Group::Beta);
  p.train_alpha = s.trains(render::Group::Alpha);
  if (o.focal_log_sigma > 0) {
    // A MAP estimate, in the units of the identity prior above (fit_stages): landmark noise
    // sigma (at least 0.1 px), a Gaussian prior on u = log(f / f_given).
    const double sigma = std::max(0.1, double(o.landmark_sigma_px)), su = o.focal_log_sigma;
    p.w_focal = sigma * sigma * p.w_landmark / double(model::kLandmarks) / (su * su);
  }
  std::vector<render::FaceParams> params = current_params();
  LandmarkSolveOptions so;
  so.max_iterations = s.steps;
  // With the detector's embedding the contour's correspondences depend on the pose: choose, solve, and choose
  // again until the choice holds. Each round's history continues the previous one.
  std::vector<double> energy;
  LandmarkSolveReport lr;
  for (int round = 0; round < (o.landmark_embedding == LandmarkEmbedding::Detector ? kContourRounds : 1); ++round) {
    std::vector<uint32_t> v = landmark_vertices_for(o, params);
    if (round > 0 && v == p.vertices) break;
    p.vertices = std::move(v);
    lr = solve_landmarks(objective_.model(), p, params, so);
    energy.insert(energy.end(), lr.energy.begin() + (round ? 1 : 0), lr.energy.end());
  }
  lr.energy = energy;
  set_landmark_vertices(p.vertices);
  for (int64_t b = 0; b < B_; ++b) {
    objective_.renderer().set_params(b, params[size_t(b)]);
    cameras_[size_t(b)] = params[size_t(b)].camera;  // refined with focal_log_sigma
  }
  // One history entry per accepted iteration (the start itself when none lowered the energy).
  const size_t h0 = rep.loss_history.size();
  rep.loss_history.insert(rep.loss_history.end(), lr.energy.begin() + 1, lr.energy.end());
  if (lr.energy.size() == 1) rep.loss_history.push_back(lr.energy[0]);
  rep.final_terms = {};
  rep.final_terms[size_t(objective::Term::Landmark)] = lr.landmark;
  rep.final_terms[size_t(objective::Term::SparseBeta)] = lr.sp_beta;
  rep.final_terms[size_t(objective::Term::SparseAlpha)] = lr.sp_alpha;
  return int(rep.loss_history.size() - h0);
}

std::vector<uint32_t> FaceFitter::landmark_vertices_for(const FitOptions& o,
                                                        const std::vector<render::FaceParams>& params) const {
  if (o.landmark_embedding == LandmarkEmbedding::Model) return {};
  return detector_landmark_vertices(objective_.model(), contour_, params, objective_.renderer().center());
}

void FaceFitter::set_landmark_vertices(const std::vector<uint32_t>& vertices) {
  const int64_t L = model::kLandmarks;
  const model::FaceModel& m = objective_.model();
  for (int64_t b = 0; b < B_; ++b)
    objective_.set_landmark_vertices(
        b, vertices.empty() ? m.landmarks
                            : std::vector<uint32_t>(vertices.begin() + b * L, vertices.begin() + (b + 1) * L));
}

FitReport FaceFitter::fit(const FitOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  FitReport rep;
  const std::vector<objective::Stage> stages = o.stages.empty() ? fit_stages(o) : o.stages;
  int total = 0;
  for (const auto& s : stages) total += s.steps;
  vk::Recorder rec(ctx_, vk::RecorderOptions{vk::Timing::None, 4096, "fit", true});
  int t = 0;
  int shown = 0;  // steps shown in the progress (a gauss-newton stage counts as its step budget)
  for (const objective::Stage& s : stages) {
    if (s.steps <= 0) continue;
    const auto ts = std::chrono::steady_clock::now();
    const size_t h0 = rep.loss_history.size();
    const auto stage_done = [&] {
      rep.stages.push_back({s.name, s.solver, int(rep.loss_history.size() - h0),
                            std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count()});
    };
    if (s.solver == "gauss-newton") {
      t += run_gauss_newton(o, s, rep);
      shown += s.steps;
      if (o.progress) o.progress(shown, total, rep.loss_history.back());
      stage_done();
      continue;
    }
    if (s.solver != "adam")
      throw InputError("stage '" + s.name + "': solver '" + s.solver + "' is unknown (adam, gauss-newton)");
    prepare(o, s);
    if (o.landmark_embedding != LandmarkEmbedding::Model)
      set_landmark_vertices(landmark_vertices_for(o, current_params()));
    rec.begin();
    record_step(rec, s, o);
    rec.end();
    for (int i = 0; i < s.steps; ++i) {
      ++t, ++shown;
      if (i > 0) opt_.set_lr(s.lr_at(i));
      rec.run();
      // The loss terms (a few dozen bytes) are the only read-back per step.
      rep.final_terms = objective_.values();
      const double loss = objective::Objective::total(rep.final_terms);
      if (!std::isfinite(loss))
        throw Error("fit diverged at step " + std::to_string(t) + " of stage '" + s.name + "' (loss is not finite)");
      rep.loss_history.push_back(loss);
      if (o.progress) o.progress(shown, total, loss);
    }
    stage_done();
  }
  // Final forward pass for the report (exact landmark error without the weights), through the
  // general assembly.
  objective_.unfreeze_eta();
  render::FaceRenderer& r = objective_.renderer();
  rec.begin();
  r.record(rec);
  rec.end();
  rec.run();
  rep.steps = t;
  rep.final_loss = rep.loss_history.empty() ? 0 : rep.loss_history.back();
  rep.photo_loss = rep.final_terms[size_t(objective::Term::Image)];
  double se = 0;
  const auto tl = objective_.landmarks().download<float>();
  for (int64_t b = 0; b < B_; ++b) {
    const auto lm = r.landmarks_2d(b);
    for (size_t i = 0; i < lm.size(); ++i) {
      const double d = lm[i] - tl[b * lm.size() + i];
      se += d * d;
    }
  }
  rep.landmark_rmse_px = std::sqrt(se / double(B_ * model::kLandmarks));
  rep.params = current_params();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace auface::fit
