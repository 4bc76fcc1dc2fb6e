#include "objective/objective.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "au/prior.h"
#include "model/contour.h"
#include "ops/elementwise.h"
#include "ops/losses.h"
#include "ops/project.h"
#include "vk/context.h"

namespace auface::objective {

namespace {

constexpr const char* kTermNames[] = {"img",      "lmk",      "G",       "id",       "sp_beta", "sp_alpha",
                                      "sp_delta", "au_label", "au_corr", "temporal", "params"};
static_assert(std::size(kTermNames) == size_t(kTerms), "one name per Term");

// The params term's buffers: beta's B x N rows, then alpha's B x K at a bindable offset.
int64_t params_alpha_offset(int64_t B, int64_t N, int64_t align) { return (B * N + align - 1) / align * align; }
int64_t params_elements(int64_t B, int64_t N, int64_t K, int64_t align) {
  return params_alpha_offset(B, N, align) + B * std::max<int64_t>(K, 1);
}

// The model restricted to the vertices `lm` (the landmarks' candidates), in the layout the
// assembly kernels read (only mean, bases and masks are set: enough for assemble_forward/backward).
model::DeviceModel landmark_device_model(vk::Context& ctx, const model::FaceModel& m, const std::vector<uint32_t>& lm) {
  const int64_t L = int64_t(lm.size()), V = m.vertices, N = m.identity_modes(), M = m.expression_shapes(),
                K = m.au_count(), Lp = model::padded_vertices(L);
  model::DeviceModel d;
  d.V = L, d.Vp = Lp, d.N = N, d.M = M, d.K = K;
  d.mean = Tensor::from<float>(ctx, model::pad_vertex_rows(m.mean, 1, V, 3, lm), {Lp, 3}, "landmark mean").slice(0, L);
  d.id_basis =
      Tensor::from<float>(ctx, model::pad_vertex_rows(m.id_basis, N, V, 3, lm), {N, Lp, 3}, "landmark identity basis");
  d.exp_basis = Tensor::from<float>(ctx, model::pad_vertex_rows(m.exp_basis, M, V, 3, lm), {M, Lp, 3},
                                    "landmark expression basis");
  d.au_masks = Tensor::from<float>(ctx, model::pad_vertex_rows(m.au_masks, K, V, 1, lm), {K, Lp}, "landmark AU masks");
  return d;
}

}  // namespace

const char* term_name(Term t) { return kTermNames[int(t)]; }

Term term_from_name(const std::string& name) {
  std::string known;
  for (int t = 0; t < kTerms; ++t) {
    if (name == kTermNames[t]) return Term(t);
    known += std::string(t ? ", " : "") + kTermNames[t];
  }
  throw InputError("loss term '" + name + "' is unknown (known: " + known + ")");
}

Objective::Objective(vk::Context& ctx, const model::FaceModel& m, int64_t batch, ops::RasterOptions raster,
                     ObjectiveOptions o)
    : ctx_(ctx),
      m_(m),
      o_(std::move(o)),
      B_(batch),
      H_(raster.height),
      W_(raster.width),
      renderer_(ctx, m, batch, raster) {
  const int64_t B = B_, V = m.vertices, L = model::kLandmarks, K = m.au_count();
  const auto& dm = renderer_.device_model();
  auto f32 = [&](Shape s, const std::string& n) { return Tensor::empty(ctx, std::move(s), DType::f32, n); };
  images_ = f32({B, H_, W_, 3}, "target images");
  images_.fill(0.0f);
  mask_ = f32({B, H_, W_}, "skin mask");
  mask_.fill(1.0f);
  lm_target_ = f32({B, L, 2}, "target landmarks");
  lm_target_.fill(0.0f);
  labels_ = f32({B, std::max<int64_t>(K, 1)}, "AU labels");
  labels_.fill(9.0f);
  lm_ids_ = Tensor::empty(ctx, {B, L}, DType::u32, "landmark vertices");
  lm_w_ = Tensor::from<float>(ctx, ops::landmark_weights(o_.landmark_weights), {L}, "landmark weights");
  // One value slot per term, each at an offset the device can bind.
  slot_stride_ = std::max<int64_t>(1, int64_t(ctx.caps().min_storage_buffer_offset_alignment) / 4);
  values_ = f32({kTerms * slot_stride_}, "loss terms");
  values_.fill(0.0f);
  lm_img_ = f32({B}, "landmark error per image");
  gX_ = f32({B, V, 3}, "gX");
  gX2_ = f32({B, V, 3}, "gX (normals)");
  gS_ = f32({B, V, 3}, "gS");
  gN_ = f32({B, V, 3}, "gN");
  gcolors_ = f32({B, V, 3}, "gcolors");
  grgb_ = f32({B, H_, W_, 3}, "grgb");
  photo_scratch_ = ops::make_photo_scratch(ctx, B * H_ * W_);
  reg_scratch_ = ops::make_l2_reg_scratch(
      ctx, std::max(B * std::max({dm.N, dm.K, dm.A, int64_t(1)}), params_elements(B, dm.N, dm.K, slot_stride_)));
  pscratch_ = ops::make_project_scratch(ctx, B, std::max<int64_t>(m.vertices, model::kLandmarks));  // both chains
  nscratch_ = ops::make_normals_scratch(ctx, B, renderer_.topology());
  ascratch_ = ops::make_assemble_scratch(ctx, ops::assemble_dims(dm, renderer_.beta));
  sscratch_ = ops::make_shade_scratch(ctx, B, V, dm.A);
  iscratch_ = ops::make_interpolate_scratch(ctx, B, V, 3);
  // The landmark chain assembles every vertex a landmark may use: the model's landmarks and
  // the lines of the jaw contour (model/contour.h).
  lm_candidates_ = model::contour_lines(m).vertices();
  lm_candidates_.insert(lm_candidates_.end(), m.landmarks.begin(), m.landmarks.end());
  std::sort(lm_candidates_.begin(), lm_candidates_.end());
  lm_candidates_.erase(std::unique(lm_candidates_.begin(), lm_candidates_.end()), lm_candidates_.end());
  const int64_t R = int64_t(lm_candidates_.size());
  lm_model_ = landmark_device_model(ctx, m, lm_candidates_);
  lm_rows_ = Tensor::empty(ctx, {B, L}, DType::u32, "landmark rows");
  for (int64_t b = 0; b < B; ++b) upload_landmark_vertices(b);  // the renderer's: the model's landmarks
  S_lm_ = f32({B, R, 3}, "S (landmarks)");
  X_lm_ = f32({B, R, 3}, "X (landmarks)");
  gX_lm_ = f32({B, R, 3}, "gX (landmarks)");
  gS_lm_ = f32({B, R, 3}, "gS (landmarks)");
  ascratch_lm_ = ops::make_assemble_scratch(ctx, ops::assemble_dims(lm_model_, renderer_.beta));
  t_anchor_row_ = f32({1, std::max<int64_t>(K, 1)}, "temporal anchor");
  t_anchor_row_.fill(0.0f);
  t_prev_ = f32({B, std::max<int64_t>(K, 1)}, "temporal previous frames");
  t_diff_ = f32({B, std::max<int64_t>(K, 1)}, "temporal differences");
  t_gdiff_ = f32({B, std::max<int64_t>(K, 1)}, "temporal gradient");
  const int64_t N = dm.N;
  tgt_off_ = params_alpha_offset(B, N, slot_stride_);
  const int64_t total = params_elements(B, N, K, slot_stride_);
  tgt_ = f32({total}, "params targets");
  tgt_.fill(0.0f);
  tgt_beta_ = tgt_.view(0, {B, N}, "target beta");
  tgt_alpha_ = tgt_.view(tgt_off_, {B, std::max<int64_t>(K, 1)}, "target alpha");
  p_diff_ = f32({total}, "params differences");
  p_gdiff_ = f32({total}, "params gradient");
}

void Objective::set_temporal_anchor(const std::vector<float>& alpha) {
  const int64_t K = m_.au_count();
  if (alpha.empty()) {
    t_anchor_ = false;
    return;
  }
  if (int64_t(alpha.size()) != K)
    throw InputError("objective: the temporal anchor needs " + std::to_string(K) + " AU values");
  for (float a : alpha)
    if (!std::isfinite(a)) throw InputError("objective: the temporal anchor holds a value that is not finite");
  t_anchor_row_.upload(alpha);
  t_anchor_ = true;
}

// L_temp: prev = [anchor (or alpha_0); alpha_0 .. alpha_{B-2}], d = alpha - prev (d_0 = 0
// without an anchor), value w / B |d|^2 (l2_reg), gd = 2 w / B d; d_b's gradient reaches
// alpha_b with + and alpha_{b-1} with - (gd shifted up a row). The anchor is a constant. The
// row shifts are transfers: a row of K floats need not start on the device's binding alignment.
void Objective::record_temporal(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g,
                                float w) {
  const int64_t B = B_, K = m_.au_count();
  if (K == 0) return;
  const auto rows = [&](const Tensor& t, int64_t b0, int64_t b1) { return t.view(b0 * K, {b1 - b0, K}); };
  rec.copy(t_anchor_ ? t_anchor_row_ : rows(x.alpha, 0, 1), rows(t_prev_, 0, 1));
  if (B > 1) rec.copy(rows(x.alpha, 0, B - 1), rows(t_prev_, 1, B));
  rec.copy(x.alpha, t_diff_);
  ops::axpy(rec, -1.0f, t_prev_, t_diff_);
  rec.fill(t_gdiff_, 0);
  ops::l2_reg(rec, t_diff_, w, t_gdiff_, slot(Term::Temporal), reg_scratch_);
  ops::axpy(rec, 1.0f, t_gdiff_, g.alpha);
  if (B > 1) {
    rec.fill(t_prev_, 0);  // now: gd shifted up a row
    rec.copy(rows(t_gdiff_, 1, B), rows(t_prev_, 0, B - 1));
    ops::axpy(rec, -1.0f, t_prev_, g.alpha);
  }
}

// L_params: d = [beta - beta*; alpha - alpha*] (padding zero on both sides), value
// w / B |d|^2 by l2_reg over the whole buffer (lambda w / B on a [1, n] view), gd = 2 w / B d,
// added into g's beta and alpha.
void Objective::record_params(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g,
                              float w) {
  const int64_t B = B_, K = m_.au_count();
  rec.fill(p_diff_, 0);
  rec.copy(x.beta, p_diff_.view(0, x.beta.shape()));
  if (K > 0) rec.copy(x.alpha, p_diff_.view(tgt_off_, x.alpha.shape()));
  ops::axpy(rec, -1.0f, tgt_, p_diff_);
  rec.fill(p_gdiff_, 0);
  ops::l2_reg(rec, p_diff_.view(0, {1, p_diff_.numel()}), w / float(B), p_gdiff_, slot(Term::Params), reg_scratch_);
  ops::axpy(rec, 1.0f, p_gdiff_.view(0, x.beta.shape()), g.beta);
  if (K > 0) ops::axpy(rec, 1.0f, p_gdiff_.view(tgt_off_, x.alpha.shape()), g.alpha);
}

void Objective::upload_landmark_vertices(int64_t b) {
  const int64_t L = model::kLandmarks;
  const std::vector<uint32_t>& v = renderer_.landmark_vertices(b);
  std::vector<uint32_t> rows;
  for (uint32_t x : v)
    rows.push_back(
        uint32_t(std::lower_bound(lm_candidates_.begin(), lm_candidates_.end(), x) - lm_candidates_.begin()));
  lm_ids_.view(b * L, {L}).upload(v);
  lm_rows_.view(b * L, {L}).upload(rows);
}

void Objective::set_landmark_vertices(int64_t b, const std::vector<uint32_t>& vertices) {
  const int64_t L = model::kLandmarks;
  if (b < 0 || b >= B_) throw InputError("objective: image " + std::to_string(b) + " is outside the batch");
  if (vertices.size() != size_t(L)) throw InputError("objective: 68 landmark vertices are needed");
  for (uint32_t v : vertices)
    if (!std::binary_search(lm_candidates_.begin(), lm_candidates_.end(), v))
      throw InputError("objective: vertex " + std::to_string(v) +
                       " is neither a landmark nor on the jaw contour's lines (model/contour.h)");
  renderer_.set_landmark_vertices(b, vertices);
  upload_landmark_vertices(b);
}

void Objective::set_options(const ObjectiveOptions& o) {
  if (o.prior_file != o_.prior_file) corr_.reset();
  o_ = o;
  lm_w_.upload(ops::landmark_weights(o_.landmark_weights));
}

Tensor Objective::slot(Term t) const { return values_.view(int64_t(t) * slot_stride_, {1}, term_name(t)); }

void Objective::prepare(const LossWeights& w) {
  for (int t = 0; t < kTerms; ++t)
    if (!(w.w[size_t(t)] >= 0) || !std::isfinite(w.w[size_t(t)]))
      throw InputError(std::string("loss weight '") + kTermNames[t] + "' must be a finite number >= 0");
  if (w[Term::Identity] > 0) {
    const int64_t F = o_.identity_group > 0 ? o_.identity_group : B_;
    if (F < 2 || B_ % F)
      throw InputError("the identity-consistency term (id) needs groups of >= 2 images dividing the batch of " +
                       std::to_string(B_) + " (group " + std::to_string(F) + ")");
  }
  if (w[Term::AuCorr] > 0 && !corr_) {
    const au::Prior prior = o_.prior_file.empty() ? au::build_prior() : au::load_prior(o_.prior_file);
    corr_ = std::make_unique<ops::AuCorrTables>(ops::make_au_corr_tables(ctx_, au::corr_pairs(prior, m_.au_ids)));
  }
  if (w[Term::Deformation] > 0 && !dg_) {
    dg_ = std::make_unique<ops::DgTemplate>(ops::make_dg_template(ctx_, m_));
    dg_scratch_ = std::make_unique<ops::DgScratch>(ops::make_dg_scratch(ctx_, renderer_.device_model(), B_));
  }
}

// Eq. 3/5/6/11/14 on the landmark rows only.
void Objective::record_landmark_chain(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g,
                                      float w) {
  ops::assemble_forward(rec, lm_model_, x.beta, x.eta, x.alpha, S_lm_);
  ops::project_forward(rec, x.pose, renderer_.camera, S_lm_, renderer_.center(), X_lm_);
  rec.fill(gX_lm_, 0);
  ops::landmark_loss(rec, X_lm_, lm_rows_, lm_target_, lm_w_, w, gX_lm_, lm_img_, slot(Term::Landmark));
  ops::project_backward(rec, x.pose, renderer_.camera, S_lm_, renderer_.center(), gX_lm_, gS_lm_, g.pose, pscratch_);
  ops::assemble_backward(rec, lm_model_, x.eta, x.alpha, gS_lm_, g.beta, g.eta, g.alpha, ascratch_lm_);
  rec.fill(g.delta, 0);
  rec.fill(g.gamma, 0);
}

void Objective::record_render_chain(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g,
                                    float w_img, float w_lmk) {
  render::FaceRenderer& r = renderer_;
  const auto& dm = r.device_model();
  r.record(rec, x);  // S, X, normals, colours, rast, rgb
  rec.fill(gX_, 0);
  if (w_lmk > 0) ops::landmark_loss(rec, r.X, lm_ids_, lm_target_, lm_w_, w_lmk, gX_, lm_img_, slot(Term::Landmark));
  ops::photometric_loss(rec, r.rgb, images_, mask_, r.rast, w_img, grgb_, slot(Term::Image), photo_scratch_);
  ops::interpolate_backward(rec, {r.colors, r.X, r.rast, dm.triangles}, grgb_, gcolors_, gX_, iscratch_);
  ops::shade_backward(rec, {dm.albedo_mean, dm.albedo_basis, x.delta, x.gamma, r.normals}, gcolors_,
                      {g.delta, g.gamma, gN_}, sscratch_);
  ops::normals_backward(rec, r.topology(), r.normal_positions(), r.face_normals, gN_, gX2_, nscratch_,
                        ops::NormalFrame::CameraFromImage);
  if (r.perspective()) ops::weak_frame_backward(rec, r.camera, r.X, gX2_);
  ops::axpy(rec, 1.0f, gX2_, gX_);
  ops::project_backward(rec, x.pose, r.camera, r.S, r.center(), gX_, gS_, g.pose, pscratch_);
  if (frozen_) {
    ops::assemble_backward(rec, frozen_->dm, frozen_->eta_identity, x.alpha, gS_, g.beta, frozen_->geta_sink, g.alpha,
                           frozen_->scratch);
    rec.fill(g.eta, 0);
  } else {
    ops::assemble_backward(rec, dm, x.eta, x.alpha, gS_, g.beta, g.eta, g.alpha, ascratch_);
  }
}

bool Objective::freeze_eta(const render::Coefficients& x) {
  unfreeze_eta();
  const int64_t B = B_, K = m_.au_count(), M = m_.expression_shapes(), V = m_.vertices;
  if (K == 0 || M == 0) return false;
  const std::vector<float> eta = x.eta.download<float>();
  for (int64_t b = 1; b < B; ++b)
    if (!std::equal(eta.begin(), eta.begin() + K * M, eta.begin() + b * K * M)) return false;
  // B_au[k, v, :] = W[k, v] sum_m eta[k, m] B_exp[m, v, :], summed in double in a fixed order.
  std::vector<float> bau(size_t(K * V * 3));
  std::vector<double> acc(size_t(V * 3));
  for (int64_t k = 0; k < K; ++k) {
    std::fill(acc.begin(), acc.end(), 0.0);
    for (int64_t mm = 0; mm < M; ++mm) {
      const double e = eta[size_t(k * M + mm)];
      if (e == 0) continue;
      const float* src = m_.exp_basis.data() + mm * V * 3;
      for (int64_t i = 0; i < V * 3; ++i) acc[size_t(i)] += e * double(src[i]);
    }
    for (int64_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c)
        bau[size_t((k * V + v) * 3 + c)] = float(double(m_.au_masks[size_t(k * V + v)]) * acc[size_t(v * 3 + c)]);
  }
  auto f = std::make_unique<Frozen>();
  f->dm = model::share_device_model(renderer_.device_model());
  f->dm.M = K;
  f->dm.exp_basis =
      Tensor::from<float>(ctx_, model::pad_vertex_rows(bau, K, V, 3), {K, f->dm.Vp, 3}, "AU blendshapes (frozen eta)");
  f->dm.au_masks = Tensor::from<float>(ctx_, model::pad_vertex_rows(std::vector<float>(size_t(K * V), 1.0f), K, V, 1),
                                       {K, f->dm.Vp}, "AU masks (ones)");
  std::vector<float> id(size_t(B * K * K), 0.0f);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t k = 0; k < K; ++k) id[size_t((b * K + k) * K + k)] = 1.0f;
  f->eta_identity = Tensor::from<float>(ctx_, id, {B, K, K}, "eta (identity)");
  f->geta_sink = Tensor::empty(ctx_, {B, K, K}, DType::f32, "d eta (unused)");
  f->scratch = ops::make_assemble_scratch(ctx_, ops::assemble_dims(f->dm, x.beta));
  frozen_ = std::move(f);
  renderer_.set_assembly(&frozen_->dm, frozen_->eta_identity);
  return true;
}

void Objective::unfreeze_eta() {
  renderer_.set_assembly(nullptr, Tensor());
  frozen_.reset();
}

void Objective::record(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g,
                       const LossWeights& w) {
  prepare(w);
  const auto& dm = renderer_.device_model();
  rec.fill(values_, 0);
  // The chain overwrites every group of g; the terms after it add into g.
  if (w[Term::Image] > 0) {
    record_render_chain(rec, x, g, w[Term::Image], w[Term::Landmark]);
  } else if (w[Term::Landmark] > 0) {
    record_landmark_chain(rec, x, g, w[Term::Landmark]);
  } else {
    for (int gi = 0; gi < render::kGroups; ++gi) rec.fill(g[render::Group(gi)], 0);
  }
  const auto& f = o_.au_probability;
  if (w[Term::AuLabel] > 0)
    ops::au_label_loss(rec, x.alpha, labels_, f, w[Term::AuLabel], g.alpha, slot(Term::AuLabel));
  if (w[Term::AuCorr] > 0) ops::au_corr_loss(rec, x.alpha, *corr_, f, w[Term::AuCorr], g.alpha, slot(Term::AuCorr));
  if (w[Term::Deformation] > 0)
    ops::deformation_loss(rec, {dm, renderer_.topology(), *dg_}, x.beta, x.eta, w[Term::Deformation], g.beta, g.eta,
                          slot(Term::Deformation), *dg_scratch_);
  if (w[Term::Identity] > 0)
    ops::id_consistency_loss(rec, x.beta, o_.identity_group > 0 ? o_.identity_group : B_, w[Term::Identity], g.beta,
                             slot(Term::Identity));
  if (w[Term::SparseBeta] > 0)
    ops::l2_reg(rec, x.beta, w[Term::SparseBeta], g.beta, slot(Term::SparseBeta), reg_scratch_);
  if (w[Term::SparseAlpha] > 0)
    ops::l2_reg(rec, x.alpha, w[Term::SparseAlpha], g.alpha, slot(Term::SparseAlpha), reg_scratch_);
  if (w[Term::SparseDelta] > 0)
    ops::l2_reg(rec, x.delta, w[Term::SparseDelta], g.delta, slot(Term::SparseDelta), reg_scratch_);
  if (w[Term::Temporal] > 0) record_temporal(rec, x, g, w[Term::Temporal]);
  if (w[Term::Params] > 0) record_params(rec, x, g, w[Term::Params]);
}

std::array<double, kTerms> Objective::values() const {
  const auto v = values_.download<float>();
  std::array<double, kTerms> out{};
  for (int t = 0; t < kTerms; ++t) out[size_t(t)] = v[size_t(t * slot_stride_)];
  return out;
}

double Objective::total(const std::array<double, kTerms>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s;
}

}  // namespace auface::objective
