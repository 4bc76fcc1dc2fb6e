#pragma once
// The fit's landmark stage as a small nonlinear least-squares problem, solved on the CPU by
// Levenberg-Marquardt (Gauss-Newton with damping) in double precision. It minimises exactly
// the landmark stage's objective (trainer/objective/objective.h: L_lmk of Eq. 14 with the landmark
// weights, plus the L_sp terms of beta and alpha, Eq. 16) over the pose, beta and alpha of
// every photo, with alpha and beta kept inside their bounds (an active set), and with one beta for all
// photos when the identity is shared. The residuals and their Jacobians come from the ops'
// double references (ops::ref::assemble_*, ops::ref::project_*), so the model, the rotation
// convention and the loss are the ones the GPU chain records, not a second copy of them.
//
// The unknowns are few (6 + K per photo, N shared): about 120 for one photo against 136
// residuals. Each iteration forms the normal equations; with a shared identity the photos'
// pose / alpha blocks are eliminated first (a Schur complement onto beta, as in bundle
// adjustment), so the cost grows linearly with the photos. A handful of iterations replaces
// the hundreds of first-order steps the landmark stage took on the GPU.
#include <cstdint>
#include <string>
#include <vector>

#include "model/contour.h"
#include "model/face_model.h"
#include "ops/project.h"
#include "render/face_params.h"

namespace auface::fit {

struct LandmarkProblem {
  std::vector<float> targets;           // [B, 68, 2] pixels (y down, centres at +0.5)
  std::vector<float> landmark_weights;  // [68], as ops::landmark_weights gives them
  // The model vertex of each photo's landmarks, [B, 68] (contour landmarks on each face's
  // silhouette: detector_landmark_vertices); empty = the model's landmarks for every photo.
  std::vector<uint32_t> vertices;
  ops::Center center{};  // the renderer's rotation centre
  double w_landmark = 0, w_beta = 0, w_alpha = 0;
  double alpha_lower = 0, alpha_upper = 0;
  double beta_lower = -1e30, beta_upper = 1e30;  // box on every identity coefficient
  bool share_identity = true;
  bool train_pose = true, train_beta = true, train_alpha = true;
  // Focal length: with w_focal > 0 the photos' pinhole cameras (render::FaceParams::camera,
  // every one a pinhole) are refined too, by one factor per group (the photos of one subject
  // share a camera: kappa_b = kappa_b,start exp(-u)), with the prior w_focal u^2 keeping
  // f = f_start exp(u) near the start. 0: the cameras stay as they are.
  double w_focal = 0;
};

struct LandmarkSolveOptions {
  int max_iterations = 30;
  // Stops when an accepted step lowers the objective by less than this fraction.
  double relative_tolerance = 1e-7;
};

struct LandmarkSolveReport {
  std::vector<double> energy;  // the objective before the first iteration and after each accepted one
  int iterations = 0;          // iterations run (accepted or rejected)
  double landmark = 0, sp_beta = 0, sp_alpha = 0;  // the final terms, weighted as the Objective reports them
  double focal_prior = 0;                          // w_focal u^2 summed over the groups (in `energy` too)
};

// The landmark stage's terms for `params` (the same values the GPU objective reports).
LandmarkSolveReport landmark_energy(const model::FaceModel& m, const LandmarkProblem& p,
                                    const std::vector<render::FaceParams>& params);

// Minimises over params (one per photo, updated in place; eta, delta, gamma untouched).
// Throws InputError for sizes that do not match the model or non-finite targets.
LandmarkSolveReport solve_landmarks(const model::FaceModel& m, const LandmarkProblem& p,
                                    std::vector<render::FaceParams>& params, const LandmarkSolveOptions& o = {});

// The 68 landmark vertices of each photo's face as a detector places them ([photos, 68]): the
// jaw contour on the silhouette (model/contour.h) of its identity's neutral face (beta; alpha
// ignored, so the AUs do not move their own correspondences) under its pose and camera.
std::vector<uint32_t> detector_landmark_vertices(const model::FaceModel& m, const model::ContourLines& c,
                                                 const std::vector<render::FaceParams>& params,
                                                 const ops::Center& center);

}  // namespace auface::fit
