#include "render/fitter.h"

#include <chrono>
#include <cmath>

#include "ops/assemble.h"
#include "au/prior.h"
#include "ops/blas.h"
#include "ops/losses.h"
#include "vk/context.h"

namespace auface::render {

namespace {

ops::RasterOptions raster_for(const std::vector<io::Image>& photos) {
  if (photos.empty()) throw InputError("fit: no images");
  ops::RasterOptions o;
  o.width = photos[0].width;
  o.height = photos[0].height;
  for (const auto& p : photos)
    if (p.width != o.width || p.height != o.height)
      throw InputError("fit: all photos must have the same size (got " + std::to_string(p.width) + "x" +
                       std::to_string(p.height) + " and " + std::to_string(o.width) + "x" + std::to_string(o.height) + ")");
  return o;
}

// Scale and translation that best map the frontal mean face's landmarks onto the target's
// (least squares, 2D similarity without rotation): the starting pose.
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

// The model restricted to its landmark vertices, in the layout the assembly kernels read
// (only mean, bases and masks are set: enough for assemble_forward/backward).
model::DeviceModel landmark_device_model(vk::Context& ctx, const model::FaceModel& m) {
  const int64_t L = model::kLandmarks, V = m.vertices, N = m.identity_modes(), M = m.expression_shapes(),
                K = m.au_count(), Lp = model::padded_vertices(L);
  model::DeviceModel d;
  d.V = L, d.Vp = Lp, d.N = N, d.M = M, d.K = K;
  const std::vector<uint32_t>& lm = m.landmarks;
  d.mean = Tensor::from<float>(ctx, model::pad_vertex_rows(m.mean, 1, V, 3, lm), {Lp, 3}, "landmark mean").slice(0, L);
  d.id_basis = Tensor::from<float>(ctx, model::pad_vertex_rows(m.id_basis, N, V, 3, lm), {N, Lp, 3}, "landmark identity basis");
  d.exp_basis = Tensor::from<float>(ctx, model::pad_vertex_rows(m.exp_basis, M, V, 3, lm), {M, Lp, 3}, "landmark expression basis");
  d.au_masks = Tensor::from<float>(ctx, model::pad_vertex_rows(m.au_masks, K, V, 1, lm), {K, Lp}, "landmark AU masks");
  return d;
}

}  // namespace

FaceFitter::FaceFitter(vk::Context& ctx, const model::FaceModel& m, const std::vector<io::Image>& photos,
                       const std::vector<std::vector<float>>& landmarks, std::vector<float> skin_mask)
    : ctx_(ctx), m_(m), B_(static_cast<int64_t>(photos.size())), renderer_(ctx, m, std::max<int64_t>(1, B_), raster_for(photos)),
      topo_(ops::make_vertex_triangles(ctx, m.triangles, m.vertices)), center_(ops::model_center(m.mean, m.landmarks)) {
  if (landmarks.size() != photos.size()) throw InputError("fit: one landmark file per image is needed");
  H_ = photos[0].height;
  W_ = photos[0].width;
  const int64_t B = B_, V = m.vertices, L = model::kLandmarks;
  const auto& dm = renderer_.device_model();
  std::vector<float> rgb, lms;
  for (int64_t b = 0; b < B; ++b) {
    rgb.insert(rgb.end(), photos[b].pixels.begin(), photos[b].pixels.end());
    if (landmarks[b].size() != size_t(2 * L)) throw InputError("fit: every image needs 68 landmarks");
    lms.insert(lms.end(), landmarks[b].begin(), landmarks[b].end());
    FaceParams p = default_params(m, std::max(H_, W_));
    p.pose = initial_pose(m, center_, landmarks[b]);
    renderer_.set_params(b, p);
  }
  if (skin_mask.empty()) skin_mask.assign(size_t(B * H_ * W_), 1.0f);
  auto f32 = [&](Shape s, const std::string& n) { return Tensor::empty(ctx, std::move(s), DType::f32, n); };
  target_ = Tensor::from<float>(ctx, rgb, {B, H_, W_, 3}, "photos");
  mask_ = Tensor::from<float>(ctx, skin_mask, {B, H_, W_}, "skin mask");
  lm_target_ = Tensor::from<float>(ctx, lms, {B, L, 2}, "target landmarks");
  lm_ids_ = Tensor::from<uint32_t>(ctx, m.landmarks, {L}, "landmark vertices");
  gX_ = f32({B, V, 3}, "gX");
  gX2_ = f32({B, V, 3}, "gX (normals)");
  gS_ = f32({B, V, 3}, "gS");
  gbeta_ = f32({B, dm.N}, "gbeta");
  gbeta_shared_ = f32({1, dm.N}, "gbeta (shared identity)");
  geta_shared_ = f32({1, dm.K, dm.M}, "geta (shared identity)");
  geta_ = f32({B, dm.K, dm.M}, "geta");
  galpha_ = f32({B, dm.K}, "galpha");
  gpose_ = f32({B, 6}, "gpose");
  gdelta_ = f32({B, dm.A}, "gdelta");
  ggamma_ = f32({B, 3, 9}, "ggamma");
  gN_ = f32({B, V, 3}, "gN");
  gcolors_ = f32({B, V, 3}, "gcolors");
  grgb_ = f32({B, H_, W_, 3}, "grgb");
  lm_loss_ = f32({1}, "landmark loss");
  lm_img_ = f32({B}, "landmark loss per image");
  photo_loss_ = f32({1}, "photometric loss");
  reg_loss_ = f32({1}, "regulariser");
  photo_scratch_ = f32({ops::photo_scratch_elements(B * H_ * W_)}, "photo scratch");
  reg_scratch_ = f32({ops::l2_reg_scratch_elements(B * std::max({dm.N, dm.K, dm.A, int64_t(1)}))}, "reg scratch");
  pscratch_ = f32({B, 11}, "project scratch");
  nscratch_ = ops::make_normals_scratch(ctx, B, topo_);
  ascratch_ = ops::make_assemble_scratch(ctx, ops::assemble_dims(dm, renderer_.beta));
  sscratch_ = ops::make_shade_scratch(ctx, B, V, dm.A);
  iscratch_ = ops::make_interpolate_scratch(ctx, B, V, 3);
  auto moments = [&](const Tensor& t) {
    Moments mo{f32(t.shape(), t.name() + ".m"), f32(t.shape(), t.name() + ".v")};
    mo.m.fill(0.0f);
    mo.v.fill(0.0f);
    return mo;
  };
  mpose_ = moments(renderer_.pose);
  mbeta_ = moments(renderer_.beta);
  malpha_ = moments(renderer_.alpha);
  mdelta_ = moments(renderer_.delta);
  mgamma_ = moments(renderer_.gamma);
  meta_ = moments(renderer_.eta);
  lm_w_ = f32({L}, "landmark weights");
  // Per-parameter learning-rate multipliers for the pose: steps of about 1 % of the scale and
  // 0.2 % of the image size per unit learning rate.
  const float s0 = initial_pose(m, center_, landmarks[0])[3];
  pose_lr_pattern_ = {1, 1, 1, 0.5f * s0, 0.2f * float(W_), 0.2f * float(H_)};
  lm_model_ = landmark_device_model(ctx, m);
  std::vector<uint32_t> seq(L);
  for (int64_t i = 0; i < L; ++i) seq[size_t(i)] = uint32_t(i);
  lm_seq_ = Tensor::from<uint32_t>(ctx, seq, {L}, "landmark rows");
  S_lm_ = f32({B, L, 3}, "S (landmarks)");
  X_lm_ = f32({B, L, 3}, "X (landmarks)");
  gX_lm_ = f32({B, L, 3}, "gX (landmarks)");
  gS_lm_ = f32({B, L, 3}, "gS (landmarks)");
  ascratch_lm_ = ops::make_assemble_scratch(ctx, ops::assemble_dims(lm_model_, renderer_.beta));
}

// Landmark stage: the same Eq. 3/5/6/11/14 chain as the full render, on the landmark rows.
void FaceFitter::record_landmark_chain(vk::Recorder& rec, const FitOptions& o) {
  FaceRenderer& r = renderer_;
  ops::assemble_forward(rec, lm_model_, r.beta, r.eta, r.alpha, S_lm_);
  ops::project_forward(rec, r.pose, S_lm_, center_, X_lm_);
  rec.fill(gX_lm_, 0);
  ops::landmark_loss(rec, X_lm_, lm_seq_, lm_target_, lm_w_, o.w_landmark, gX_lm_, lm_img_, lm_loss_);
  ops::project_backward(rec, r.pose, S_lm_, center_, gX_lm_, gS_lm_, gpose_, pscratch_);
  ops::assemble_backward(rec, lm_model_, r.eta, r.alpha, gS_lm_, gbeta_, geta_, galpha_, ascratch_lm_);
}

void FaceFitter::record_step(vk::Recorder& rec, bool photo, int t, const FitOptions& o, float lr_scale) {
  FaceRenderer& r = renderer_;
  const auto& dm = r.device_model();
  if (!photo) {
    record_landmark_chain(rec, o);
  } else {
    r.record(rec);  // forward: S, X, normals, colours, rast, rgb
    rec.fill(gX_, 0);
    ops::landmark_loss(rec, r.X, lm_ids_, lm_target_, lm_w_, o.w_landmark, gX_, lm_img_, lm_loss_);
    ops::photometric_loss(rec, r.rgb, target_, mask_, r.rast, o.w_photo, grgb_, photo_loss_, photo_scratch_);
    ops::interpolate_backward(rec, r.colors, r.X, r.rast, dm.triangles, grgb_, gcolors_, gX_, iscratch_);
    ops::shade_backward(rec, dm.albedo_mean, dm.albedo_basis, r.delta, r.gamma, r.normals, gcolors_, gdelta_, ggamma_,
                        gN_, sscratch_);
    ops::normals_backward(rec, topo_, r.X, gN_, gX2_, nscratch_, ops::NormalFrame::CameraFromImage);
    ops::axpy(rec, 1.0f, gX2_, gX_);
    ops::project_backward(rec, r.pose, r.S, center_, gX_, gS_, gpose_, pscratch_);
    ops::assemble_backward(rec, dm, r.eta, r.alpha, gS_, gbeta_, geta_, galpha_, ascratch_);
  }
  // The AU-aware terms, before the regularisers; each adds into the coefficient gradients.
  if (o.w_au_label > 0) ops::au_label_loss(rec, r.alpha, labels_, o.au_probability, o.w_au_label, galpha_, au_loss_);
  if (o.w_au_corr > 0) ops::au_corr_loss(rec, r.alpha, *corr_, o.au_probability, o.w_au_corr, galpha_, au_loss_);
  if (o.w_deformation > 0)
    ops::deformation_loss(rec, dm, topo_, *dg_, r.beta, r.eta, o.w_deformation, gbeta_, geta_, au_loss_, *dg_scratch_);
  if (o.w_identity > 0 && !o.share_identity)
    ops::id_consistency_loss(rec, r.beta, o.identity_group > 0 ? o.identity_group : B_, o.w_identity, gbeta_, au_loss_);
  ops::l2_reg(rec, r.beta, o.w_beta, gbeta_, reg_loss_, reg_scratch_);
  ops::l2_reg(rec, r.alpha, o.w_alpha, galpha_, reg_loss_, reg_scratch_);
  if (photo) ops::l2_reg(rec, r.delta, o.w_delta, gdelta_, reg_loss_, reg_scratch_);

  ops::AdamOptions a;
  a.lr = o.lr * lr_scale;
  ops::AdamOptions pose = a;
  pose.lr_pattern = pose_lr_pattern_;  // radians, pixels per model unit, pixels
  ops::adam_step(rec, r.pose, gpose_, mpose_.m, mpose_.v, pose, t);
  // The subject's parameters (beta; eta with fit_eta) shared by all photos: the photos'
  // gradients summed in order (sum_rows, into a tensor of its own: row views need not be
  // 16-byte aligned), row 0 stepped and copied to every row.
  const auto step_shared = [&](const Tensor& param, const Tensor& grad, const Tensor& shared, Moments& mo) {
    ops::sum_rows(rec, grad, B_, shared, "fit/shared " + param.name() + " gradient");
    ops::adam_step(rec, param.slice(0, 1), shared, mo.m.slice(0, 1), mo.v.slice(0, 1), a, t);
    for (int64_t b = 1; b < B_; ++b) rec.copy(param.slice(0, 1), param.slice(b, b + 1));
  };
  const bool shared = o.share_identity && B_ > 1;
  if (shared)
    step_shared(r.beta, gbeta_, gbeta_shared_, mbeta_);
  else
    ops::adam_step(rec, r.beta, gbeta_, mbeta_.m, mbeta_.v, a, t);
  ops::AdamOptions au = a;
  au.lower = o.alpha_lower;
  au.upper = o.alpha_upper;
  ops::adam_step(rec, r.alpha, galpha_, malpha_.m, malpha_.v, au, t);
  if (o.fit_eta) {
    if (shared)
      step_shared(r.eta, geta_, geta_shared_, meta_);
    else
      ops::adam_step(rec, r.eta, geta_, meta_.m, meta_.v, a, t);
  }
  if (photo) {
    ops::adam_step(rec, r.delta, gdelta_, mdelta_.m, mdelta_.v, a, t);
    ops::adam_step(rec, r.gamma, ggamma_, mgamma_.m, mgamma_.v, a, t);
  }
}

void FaceFitter::prepare_au_terms(const FitOptions& o) {
  if (!au_loss_.defined()) au_loss_ = Tensor::empty(ctx_, {1}, DType::f32, "AU loss");
  const int64_t K = m_.au_count();
  if (o.w_au_label > 0) {
    if (o.au_labels.size() != size_t(B_ * K))
      throw InputError("fit: AU labels need " + std::to_string(B_) + " x " + std::to_string(K) + " values (images x AUs)");
    labels_ = Tensor::from<float>(ctx_, o.au_labels, {B_, K}, "AU labels");
  }
  if (o.w_au_corr > 0 && !corr_) {
    const au::Prior prior = o.prior_file.empty() ? au::build_prior() : au::load_prior(o.prior_file);
    corr_ = std::make_unique<ops::AuCorrTables>(ops::make_au_corr_tables(ctx_, prior, m_.au_ids));
  }
  if (o.w_deformation > 0 && !dg_) {
    dg_ = std::make_unique<ops::DgTemplate>(ops::make_dg_template(ctx_, m_));
    dg_scratch_ = std::make_unique<ops::DgScratch>(ops::make_dg_scratch(ctx_, renderer_.device_model(), B_));
  }
  if (o.w_identity > 0 && !o.share_identity) {
    const int64_t F = o.identity_group > 0 ? o.identity_group : B_;
    if (F < 2 || B_ % F) throw InputError("fit: the identity-consistency term needs groups of >= 2 photos dividing " + std::to_string(B_));
  }
}

FitReport FaceFitter::fit(const FitOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  FitReport rep;
  prepare_au_terms(o);
  lm_w_.upload(ops::landmark_weights(o.landmark_weights));
  vk::Recorder rec(ctx_, vk::RecorderOptions{vk::Timing::None, 4096, "fit", true});
  const int total = o.landmark_steps + o.photo_steps;
  int t = 0;
  for (int stage = 0; stage < 2; ++stage) {
    const int steps = stage == 0 ? o.landmark_steps : o.photo_steps;
    for (int i = 0; i < steps; ++i) {
      ++t;
      const float cosine = 0.05f + 0.95f * 0.5f * (1.0f + std::cos(3.14159265f * float(i) / float(std::max(1, steps))));
      rec.begin();
      record_step(rec, stage == 1, stage == 1 ? i + 1 : t, o, cosine);
      rec.end();
      rec.run();
      // Reading two floats back per step is the only host round trip (progress and history).
      const double lm = lm_loss_.download<float>()[0], ph = stage == 1 ? photo_loss_.download<float>()[0] : 0.0;
      const double loss = lm + ph;
      if (!std::isfinite(loss)) throw Error("fit diverged at step " + std::to_string(t) + " (loss is not finite)");
      rep.loss_history.push_back(loss);
      if (o.progress) o.progress(t, total, loss);
    }
    if (stage == 0) {  // the photometric stage starts its own Adam moments for every parameter
      for (Moments* mo : {&mpose_, &mbeta_, &malpha_, &mdelta_, &mgamma_, &meta_}) {
        mo->m.fill(0.0f);
        mo->v.fill(0.0f);
      }
    }
  }
  // Final forward pass for the report (exact landmark error without the weights).
  rec.begin();
  renderer_.record(rec);
  rec.end();
  rec.run();
  rep.steps = t;
  rep.final_loss = rep.loss_history.empty() ? 0 : rep.loss_history.back();
  rep.photo_loss = o.photo_steps > 0 ? photo_loss_.download<float>()[0] : 0.0;
  double se = 0;
  const auto tl = lm_target_.download<float>();
  for (int64_t b = 0; b < B_; ++b) {
    const auto lm = renderer_.landmarks_2d(b);
    for (size_t i = 0; i < lm.size(); ++i) {
      const double d = lm[i] - tl[b * lm.size() + i];
      se += d * d;
    }
  }
  rep.landmark_rmse_px = std::sqrt(se / double(B_ * model::kLandmarks));
  const auto dl = [](const Tensor& x) { return x.download<float>(); };
  const auto pose = dl(renderer_.pose), beta = dl(renderer_.beta), alpha = dl(renderer_.alpha), eta = dl(renderer_.eta),
             delta = dl(renderer_.delta), gamma = dl(renderer_.gamma);
  const auto& dm = renderer_.device_model();
  for (int64_t b = 0; b < B_; ++b) {
    auto row = [&](const std::vector<float>& v, int64_t n) { return std::vector<float>(v.begin() + b * n, v.begin() + (b + 1) * n); };
    rep.params.push_back(FaceParams{row(pose, 6), row(beta, dm.N), row(alpha, dm.K), row(eta, dm.K * dm.M),
                                    row(delta, dm.A), row(gamma, 27)});
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace auface::render
