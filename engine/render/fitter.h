#pragma once
// Analysis-by-synthesis fitting of the face model to photos with 68 landmarks: the
// forward chain of FaceRenderer, the landmark (Eq. 14), photometric (Eq. 13) and coefficient
// (Eq. 16) losses, every op's backward, and Adam, all recorded on the GPU; the host reads
// back only the loss values. Coarse to fine: landmarks first (pose, beta, alpha; assembled
// and projected on the 68 landmark vertices only), then the photometric term joins (and
// delta, gamma). Several photos of one person share beta.
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "io/image.h"
#include "ops/assemble.h"
#include "ops/au_losses.h"
#include "ops/deformation.h"
#include "ops/normals.h"
#include "render/face_renderer.h"

namespace auface::render {

struct FitOptions {
  int landmark_steps = 200, photo_steps = 250;
  // Loss weights. The landmark term is the weighted mean squared error in pixels^2 (about
  // Deep3DFaceRecon's 1.6e-3 at 224 x 224); the photometric term the mean colour distance.
  float w_landmark = 3e-2f;
  float w_photo = 1.0f;
  float w_beta = 1e-4f, w_alpha = 1e-4f, w_delta = 1e-3f;
  std::string landmark_weights = "deep3d";
  bool fit_eta = false;
  bool share_identity = true;  // one beta (and eta, with fit_eta) for all photos (of one person)
  float lr = 0.01f;
  // Bounds on the AU coefficients alpha (projected Adam). alpha_k is the intensity of AU k in
  // units of its template motion, so it is kept non-negative: a negative value would be the
  // opposite motion, which no AU describes (docs/au.md has the measurements).
  float alpha_lower = 0.0f, alpha_upper = std::numeric_limits<float>::max();
  // The AU-aware terms (paper Eq. 4, 8, 10, 15), each on when its weight is positive.
  float w_au_label = 0, w_au_corr = 0, w_deformation = 0, w_identity = 0;
  ops::AuProbability au_probability;
  std::string prior_file;               // AU prior for w_au_corr (default: assets' data-free prior)
  std::vector<float> au_labels;         // [images, K] for w_au_label: 0, 1, or 9 = not coded
  int64_t identity_group = 0;           // w_identity: images per subject (F); 0 = all photos
  std::function<void(int step, int total, double loss)> progress;
};

struct FitReport {
  std::vector<FaceParams> params;
  double landmark_rmse_px = 0, photo_loss = 0, final_loss = 0, seconds = 0;
  int steps = 0;
  std::vector<double> loss_history;  // one value per step (total of the active terms)
};

class FaceFitter {
 public:
  FaceFitter(vk::Context& ctx, const model::FaceModel& m, const std::vector<io::Image>& photos,
             const std::vector<std::vector<float>>& landmarks, std::vector<float> skin_mask = {});
  FitReport fit(const FitOptions& o);
  FaceRenderer& renderer() { return renderer_; }
  // One optimisation step (forward, the active losses, every backward, Adam), as fit() records
  // it; public for the benchmark. Call prepare(o) once first.
  void prepare(const FitOptions& o) { prepare_au_terms(o); }
  void record_step(vk::Recorder& rec, bool photo, int t, const FitOptions& o, float lr_scale);

 private:
  vk::Context& ctx_;
  const model::FaceModel& m_;
  int64_t B_, H_, W_;
  FaceRenderer renderer_;
  ops::VertexTriangles topo_;
  ops::Center center_;
  Tensor target_, mask_, lm_target_, lm_ids_, lm_w_;
  Tensor gX_, gX2_, gS_, gbeta_, gbeta_shared_, geta_, geta_shared_, galpha_, gpose_, gdelta_, ggamma_, gN_, gcolors_, grgb_;
  Tensor lm_loss_, lm_img_, photo_loss_, reg_loss_, photo_scratch_, reg_scratch_, pscratch_;
  ops::AssembleScratch ascratch_;
  // The landmark stage needs only the 68 landmark vertices: a device model of just those
  // rows (mean, bases, masks) and its own small S, X and gradients.
  model::DeviceModel lm_model_;
  Tensor lm_seq_, S_lm_, X_lm_, gX_lm_, gS_lm_;
  ops::AssembleScratch ascratch_lm_;
  void record_landmark_chain(vk::Recorder& rec, const FitOptions& o);
  ops::ShadeScratch sscratch_;
  ops::InterpolateScratch iscratch_;
  ops::NormalsScratch nscratch_;
  struct Moments {
    Tensor m, v;
  };
  Moments mpose_, mbeta_, malpha_, mdelta_, mgamma_, meta_;
  std::vector<float> pose_lr_pattern_;
  // AU terms (made on first use).
  void prepare_au_terms(const FitOptions& o);
  std::unique_ptr<ops::AuCorrTables> corr_;
  std::unique_ptr<ops::DgTemplate> dg_;
  std::unique_ptr<ops::DgScratch> dg_scratch_;
  Tensor labels_, au_loss_;
};

}  // namespace auface::render
