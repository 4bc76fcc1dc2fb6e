#pragma once
// Analysis-by-synthesis fitting of the face model to photos with 68 landmarks: per-image
// coefficients are the leaves of the shared objective (trainer/objective/objective.h), stepped by one
// AdamW over the coefficient buffer, stage by stage (trainer/objective/stage.h). The default schedule is
// coarse to fine: landmarks first (pose, beta, alpha; the objective then assembles only the
// 68 landmark vertices), then the photometric term joins (and delta, gamma). Several photos of
// one person share beta (and eta with fit_eta). Each stage is recorded once and resubmitted;
// the host reads back only the loss terms.
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "io/image.h"
#include "model/contour.h"
#include "nn/optim.h"
#include "objective/objective.h"
#include "objective/stage.h"

namespace auface::fit {

// The landmark stage's solver (FitOptions::landmark_solver) and the model vertex of each
// landmark (FitOptions::landmark_embedding); the names are the CLI's and the reports'.
enum class LandmarkSolver { Auto, GaussNewton, Adam };
enum class LandmarkEmbedding { Model, Detector };
const std::map<std::string, LandmarkSolver>& landmark_solver_names();        // auto, gauss-newton, adam
const std::map<std::string, LandmarkEmbedding>& landmark_embedding_names();  // model, detector

struct FitOptions {
  int landmark_steps = 200, photo_steps = 120;
  // Loss weights. The landmark term is the weighted mean squared error in pixels^2 (about
  // Deep3DFaceRecon's 1.6e-3 at 224 x 224); the photometric term the mean colour distance.
  float w_landmark = 3e-2f;
  float w_photo = 1.0f;
  float w_beta = 1e-4f, w_alpha = 1e-4f, w_delta = 1e-3f;  // L_sp (Eq. 16)
  // The landmarks' noise (standard deviation per coordinate, pixels of the fitted image): it
  // sets the identity prior of the landmark stage (fit_stages). 1.5 px suits a detector such as
  // dlib's on a 224 crop; exact landmarks (renders) are better served by 0.5 or less.
  float landmark_sigma_px = 1.5f;
  // The AU intensities' prior, in the same MAP reading: alpha_k ~ N(0, alpha_prior_sigma^2)
  // (units of the template's full motion), so both stages weigh |alpha|^2 by
  // sigma^2 w_landmark / (68 alpha_prior_sigma^2), w_alpha the floor; 0 = w_alpha alone. With
  // dlib's noise (1.5 px) and 0.25 that is 1.6e-2: small per-frame motions the landmarks cannot
  // tell from their noise stay 0 (docs/fit.md has what it did on real faces and renders).
  float alpha_prior_sigma = 0.25f;
  // The model vertex of each landmark (the landmark embedding): Model (the model's own
  // landmark vertices: right for landmarks projected from the model, as in its renders) or
  // Detector (where a 2D detector such as dlib puts them: the jaw contour, iBUG 0-16, on the
  // outline of the cheek and jaw, re-chosen for each face's pose on the lines of
  // model/contour.h; the inner points are the model's). With Detector the gauss-newton landmark stage alternates
  // choosing and solving until the choice holds (at most kContourRounds solves), and every
  // other stage starts from the choice for its start.
  LandmarkEmbedding landmark_embedding = LandmarkEmbedding::Model;
  bool fit_eta = false;
  bool share_identity = true;  // one beta (and eta, with fit_eta) for all photos (of one person)
  float lr = 0.01f;
  // The landmark stage's solver: GaussNewton (trainer/fit/landmark_solver.h; a handful of CPU
  // iterations), Adam (GPU steps at lr), or Auto: gauss-newton unless the stage has terms
  // or groups it does not take (the AU terms, fit_eta), then adam.
  LandmarkSolver landmark_solver = LandmarkSolver::Auto;
  // Bounds on the AU coefficients alpha (projected Adam). alpha_k is the intensity of AU k in
  // units of its template motion, so it is kept non-negative: a negative value would be the
  // opposite motion, which no AU describes (docs/au.md has the measurements).
  float alpha_lower = 0.0f, alpha_upper = std::numeric_limits<float>::max();
  // Bound on every identity coefficient, in standard deviations of the model's population
  // (|beta_n| <= beta_bound; the model's bases are one sigma per mode). Noisy landmarks of a
  // real photo otherwise pull some modes to 5-7 sigma: faces no population holds (docs/fit.md).
  float beta_bound = 3.0f;
  // The focal length of pinhole cameras (set_cameras): 0 keeps them as given; > 0 refines them
  // in the gauss-newton landmark stage (one factor per subject) under a log-normal prior centred
  // on the given focal length with this standard deviation of log f (docs/fit.md).
  float focal_log_sigma = 0;
  // Temporal smoothness of alpha over consecutive frames (Objective::set_temporal_anchor),
  // in the photometric stage: for the frames of a sequence (trainer/fit/sequence.h), 0 = off.
  float w_temporal = 0;
  // The AU-aware terms (paper Eq. 4, 8, 10, 15), each on when its weight is positive.
  float w_au_label = 0, w_au_corr = 0, w_deformation = 0, w_identity = 0;
  std::vector<float> au_labels;  // [images, K] for w_au_label: 0, 1, or 9 = not coded
  // The objective's own options, as TrainConfig holds them: the landmark weights' preset, Eq. 7's
  // tau and epsilon (the AU terms and aus.csv), the AU prior of w_au_corr (default: the assets'
  // data-free prior), and w_identity's images per subject (F; 0 = all photos).
  objective::ObjectiveOptions objective;
  // The schedule; empty = fit_stages(*this), the two stages the fields above describe.
  std::vector<objective::Stage> stages;
  std::function<void(int step, int total, double loss)> progress;
};

inline constexpr int kContourRounds = 4;

// Scale and translation that best map the frontal mean face's landmarks (about centre c) onto
// lm (least squares, 2D similarity without rotation): the fit's starting pose.
std::vector<float> initial_pose(const model::FaceModel& m, const ops::Center& c, const std::vector<float>& lm);

// Why the gauss-newton solver cannot run stage s ({} when it can).
std::string gauss_newton_refusal(const objective::Stage& s);
// The default coarse-to-fine schedule of `o` as stage data.
std::vector<objective::Stage> fit_stages(const FitOptions& o);
objective::ObjectiveOptions objective_options(const FitOptions& o);

struct FitReport {
  std::vector<render::FaceParams> params;
  double landmark_rmse_px = 0, photo_loss = 0, final_loss = 0, seconds = 0;
  int steps = 0;                     // entries of loss_history: adam steps plus accepted gauss-newton iterations
  std::vector<double> loss_history;  // one value per step: the sum of the stage's terms
  std::array<double, objective::kTerms> final_terms{};  // each term's value at the last step
  struct StageRun {
    std::string name, solver;
    int steps = 0;       // its entries in loss_history (adam: steps; gauss-newton: accepted iterations)
    double seconds = 0;  // wall time
  };
  std::vector<StageRun> stages;  // in order
};

class FaceFitter {
 public:
  FaceFitter(vk::Context& ctx, const model::FaceModel& m, const std::vector<io::Image>& photos,
             const std::vector<std::vector<float>>& landmarks, std::vector<float> skin_mask = {});
  FitReport fit(const FitOptions& o);
  // Starts from these parameters (one per photo; e.g. a network's prediction) instead of the
  // mean face placed on the landmarks. Their cameras are ignored: the fit keeps its own.
  void set_start(const std::vector<render::FaceParams>& params);
  // The photos' cameras (render::FaceParams::camera: empty = weak perspective, the default),
  // fixed during the fit and returned in every FitReport's params.
  void set_cameras(const std::vector<std::vector<float>>& cameras);
  render::FaceRenderer& renderer() { return objective_.renderer(); }
  objective::Objective& objective() { return objective_; }
  // One optimisation step of a stage (objective, shared identity, AdamW), as fit() records it;
  // public for the benchmark. Call prepare(o, stage) first (targets, options, rules).
  void prepare(const FitOptions& o, const objective::Stage& s);
  void record_step(vk::Recorder& rec, const objective::Stage& s, const FitOptions& o);
  // The parameters the fit holds now, one per photo (a device read-back).
  std::vector<render::FaceParams> current_params();

 private:
  int run_gauss_newton(const FitOptions& o, const objective::Stage& s, FitReport& rep);
  // The photos' landmark vertices for params under o.landmark_embedding ({} for "model").
  std::vector<uint32_t> landmark_vertices_for(const FitOptions& o, const std::vector<render::FaceParams>& params) const;
  void set_landmark_vertices(const std::vector<uint32_t>& vertices);

  vk::Context& ctx_;
  int64_t B_;
  objective::Objective objective_;
  Tensor grad_;  // the coefficients' gradient, same layout as the renderer's coefficient buffer
  render::Coefficients g_;
  Tensor gbeta_shared_, geta_shared_;
  nn::AdamW opt_;
  std::vector<float> pose_lr_pattern_;
  std::vector<std::vector<float>> cameras_;  // one per photo
  model::ContourLines contour_;              // the jaw contour's lines, for the "detector" embedding
};

}  // namespace auface::fit
