#pragma once
// The training objective of the paper (Sec. 3.3, Algorithm 1), shared by fitting and training.
// For a batch of coefficients x (render/coefficients.h: the fit's own buffer, or the network
// head's output) it records, into one command buffer and without a host round trip:
//   the render chain   assemble (Eq. 3, 5, 6) -> project (Eq. 11) -> normals -> shade (Eq. 2)
//                      -> rasterise -> interpolate;
//   the weighted terms L_img (Eq. 13), L_lmk (14), L_G (15), L_id (4), L_sp (16, one term per
//                      coefficient group), L_au-label (8), L_au-corr (10), each recorded only
//                      when its weight is positive and each written to its own slot;
//   the backward       of every op in reverse, to g = dL/dx (the same layout as x).
// g is overwritten: every group is written, zero where no recorded term depends on it.
// Without the image term only the 68 landmark vertices are assembled and projected (the
// landmark stage of the fit costs a small fraction of a full render); with neither image nor
// landmark term no chain is recorded (the coefficient terms alone).
#include <array>
#include <memory>
#include <string>

#include "model/device_model.h"
#include "ops/assemble.h"
#include "ops/au_losses.h"
#include "ops/deformation.h"
#include "ops/normals.h"
#include "ops/raster.h"
#include "ops/shade.h"
#include "render/face_renderer.h"

namespace auface::objective {

enum class Term : int {
  Image,
  Landmark,
  Deformation,
  Identity,
  SparseBeta,
  SparseAlpha,
  SparseDelta,
  AuLabel,
  AuCorr,
  Temporal,
  Params
};
inline constexpr int kTerms = 11;
static_assert(kTerms == int(Term::Params) + 1, "kTerms counts the Terms: Params is the last");
// Names as configs and logs spell them: img, lmk, G, id, sp_beta, sp_alpha, sp_delta, au_label, au_corr,
// temporal, params.
const char* term_name(Term t);
Term term_from_name(const std::string& name);  // InputError listing the names

struct LossWeights {
  std::array<float, kTerms> w{};  // 0 = not recorded
  float& operator[](Term t) { return w[size_t(t)]; }
  float operator[](Term t) const { return w[size_t(t)]; }
};

struct ObjectiveOptions {
  std::string landmark_weights = "deep3d";  // ops::landmark_weights preset
  ops::AuProbability au_probability;        // Eq. 7 for the AU terms
  std::string prior_file;                   // AU prior for L_au-corr ({} = the data-free prior in assets)
  int64_t identity_group = 0;               // F of Eq. 4: consecutive images per subject; 0 = the whole batch
};

class Objective {
 public:
  Objective(vk::Context& ctx, const model::FaceModel& m, int64_t batch, ops::RasterOptions raster,
            ObjectiveOptions o = {});

  const ObjectiveOptions& options() const { return o_; }
  void set_options(const ObjectiveOptions& o);

  // Targets, written by the caller between submissions (Tensor::upload or a loader's copy).
  Tensor images() const { return images_; }        // f32[B,H,W,3] in [0, 1]
  Tensor skin_mask() const { return mask_; }       // f32[B,H,W], 1 = skin (ones at first)
  Tensor landmarks() const { return lm_target_; }  // f32[B,68,2] pixels (y down, centres at +0.5)
  Tensor au_labels() const { return labels_; }     // f32[B,K]: 0, 1, other = not coded (9 at first)
  // The params term's targets (not in the paper: synthetic data's ground truth): identity
  // f32[B,N] and AU activations f32[B,K], zero at first.
  Tensor target_beta() const { return tgt_beta_; }
  Tensor target_alpha() const { return tgt_alpha_; }
  // The model vertex of each of image b's landmarks (the model's landmarks at first): a
  // landmark vertex or a vertex of the jaw contour's lines (model/contour.h; InputError
  // otherwise). The renderer's landmarks_2d follows.
  void set_landmark_vertices(int64_t b, const std::vector<uint32_t>& vertices);

  // The temporal term (fitting a sequence; not in the paper): w / B sum_b |alpha_b - alpha_{b-1}|^2
  // over the batch's images as consecutive frames, alpha_{-1} = the anchor (the frame before
  // the batch: K values) when one is set; without one the sum starts at b = 1. Read at record
  // time: set the anchor before recording.
  void set_temporal_anchor(const std::vector<float>& alpha);
  // The params term (training on synthetic data, whose rows carry the parameters they were
  // rendered from; not in the paper): w / B sum_b (|beta_b - beta*_b|^2 + |alpha_b - alpha*_b|^2),
  // the shape coefficients against target_beta() / target_alpha(). Pose, light and albedo are
  // left out: an aligned crop moves the pose, and only the shape enters the vertex error.
  // Eta held fixed (a fitting stage that does not train it): the personalised AU blendshapes
  // B_au[k] = W_k (.) sum_m eta[k,m] B_exp[m] of x's eta (the same in every image) are made
  // once on the host, and the render chain assembles S = mean + B_id beta + sum_k alpha_k
  // B_au[k] from them: K shapes per vertex instead of M expression shapes combined for each of
  // K AUs (a third of the assembly's arithmetic on ICT). g.eta is then not computed: it is
  // zero. The landmark chain is unchanged (it is small). Read when recording; call between
  // submissions. Returns false (and stays general) when the images' eta differ, e.g. a
  // network's per-image prediction. unfreeze_eta() returns to the general chain.
  bool freeze_eta(const render::Coefficients& x);
  void unfreeze_eta();
  bool eta_frozen() const { return frozen_.get() != nullptr; }
  // Records the terms of w with positive weight for x, and their backward into g. Throws
  // InputError for a negative or non-finite weight or a batch L_id cannot group.
  void record(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g, const LossWeights& w);
  // Each term's weighted value from the last submission (0 for terms not recorded), and their sum.
  std::array<double, kTerms> values() const;
  static double total(const std::array<double, kTerms>& v);
  // Landmark term per image (unweighted mean squared pixel error with the landmark weights).
  std::vector<float> landmark_error_per_image() const { return lm_img_.download<float>(); }

  // The render chain's buffers (S, X, rast, rgb ...) after a recording with the image term.
  render::FaceRenderer& renderer() { return renderer_; }
  const render::FaceRenderer& renderer() const { return renderer_; }
  const render::CoefficientLayout& layout() const { return renderer_.layout(); }
  int64_t batch() const { return B_; }
  const model::FaceModel& model() const { return m_; }

 private:
  void record_landmark_chain(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g, float w);
  void record_render_chain(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g, float w_img,
                           float w_lmk);
  Tensor slot(Term t) const;
  void upload_landmark_vertices(int64_t b);  // the renderer's vertices of image b, and their candidate rows
  void prepare(const LossWeights& w);
  void record_temporal(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g, float w);
  void record_params(vk::Recorder& rec, const render::Coefficients& x, const render::Coefficients& g, float w);

  vk::Context& ctx_;
  const model::FaceModel& m_;
  ObjectiveOptions o_;
  int64_t B_, H_, W_;
  render::FaceRenderer renderer_;
  Tensor images_, mask_, lm_target_, labels_, lm_ids_, lm_w_;
  Tensor values_, lm_img_;
  int64_t slot_stride_ = 1;
  // Full chain: gradients of the intermediates and scratch.
  Tensor gX_, gX2_, gS_, gN_, gcolors_, grgb_, photo_scratch_, reg_scratch_, pscratch_;
  ops::AssembleScratch ascratch_;
  ops::ShadeScratch sscratch_;
  ops::InterpolateScratch iscratch_;
  ops::NormalsScratch nscratch_;
  // Landmark chain: the model restricted to the landmarks' candidate vertices (sorted), its own
  // S, X and gradients (each image's 68 vertices: the renderer's landmark_vertices).
  std::vector<uint32_t> lm_candidates_;
  model::DeviceModel lm_model_;
  Tensor lm_rows_, S_lm_, X_lm_, gX_lm_, gS_lm_;
  ops::AssembleScratch ascratch_lm_;
  // The temporal term: the anchor, each frame's previous frame, the differences, their gradient.
  Tensor t_anchor_row_, t_prev_, t_diff_, t_gdiff_;
  bool t_anchor_ = false;
  // The params term: targets and differences in one buffer each, beta's rows then alpha's at an
  // offset the device can bind (tgt_off_ floats).
  Tensor tgt_, tgt_beta_, tgt_alpha_, p_diff_, p_gdiff_;
  int64_t tgt_off_ = 0;
  // freeze_eta: the device model with B_au as its K expression shapes (masks of ones), eta as
  // the K x K identity, its backward scratch and a sink for the eta gradient it implies.
  struct Frozen {
    model::DeviceModel dm;
    Tensor eta_identity, geta_sink;
    ops::AssembleScratch scratch;
  };
  std::unique_ptr<Frozen> frozen_;
  // AU-aware terms, made on first use.
  std::unique_ptr<ops::AuCorrTables> corr_;
  std::unique_ptr<ops::DgTemplate> dg_;
  std::unique_ptr<ops::DgScratch> dg_scratch_;
};

}  // namespace auface::objective
