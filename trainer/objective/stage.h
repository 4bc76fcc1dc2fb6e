#pragma once
// A stage of optimisation as data (paper Algorithm 1): its loss terms and weights, what it
// trains, how long, and its learning-rate schedule. The fit's coarse-to-fine schedule is two
// stages of this kind (landmarks, then photometric); the trainer's three stages are others.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "objective/objective.h"
#include "render/coefficients.h"

namespace auface::objective {

struct Stage {
  std::string name;
  LossWeights weights;
  std::vector<render::Group> train;  // the coefficient groups that step (fitting)
  int steps = 0;
  float lr = 0.01f;
  // Cosine schedule over the stage from lr down to lr * lr_floor (1 = constant).
  float lr_floor = 0.05f;
  // Training: how batches are drawn (trainer/data/dataset.h Sampling: plain, triplets, labelled,
  // mixed), the images per subject of a group (F of Eq. 4; triplets, and mixed when >= 2),
  // and for mixed, each source's share of a batch.
  std::string sampling = "plain";
  int64_t group = 3;
  std::map<std::string, double> mix;
  std::string manifest;  // training rows of this stage ({} = the config's data.train)
  // How a fit steps the stage: "adam" (the recorded GPU step, resubmitted `steps` times) or
  // "gauss-newton" (trainer/fit/landmark_solver.h, on the CPU: the landmark and L_sp terms only,
  // pose / beta / alpha; `steps` caps its iterations). Training uses adam.
  std::string solver = "adam";
  float lr_at(int i) const {
    const double c = 0.5 * (1.0 + std::cos(3.14159265358979323846 * double(i) / double(std::max(1, steps))));
    return float(double(lr) * (double(lr_floor) + (1.0 - double(lr_floor)) * c));
  }
  bool trains(render::Group g) const {
    for (auto t : train)
      if (t == g) return true;
    return false;
  }
};

}  // namespace auface::objective
