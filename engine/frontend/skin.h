#pragma once
// The photo's skin mask A_m for the photometric loss (paper Eq. 13): a per-image colour model
// of the skin, so that hair, glasses, beards, hands and background drop out of the loss
// wherever the render lands on them.
//
// Samples: the pixels inside the face outline (jaw 0-16, then brows 26..17) minus the eyes
// (36-41, 42-47) and the inner mouth (60-67). Model: a Gaussian in YCbCr (BT.601, of the
// stored sRGB values) with the luma variance inflated 4x (shading changes luma far more
// than chroma), fitted robustly: three refits on the samples within Mahalanobis distance
// d^2 < 9 of the previous fit. Mask: 1 for d^2 <= 8, falling linearly to 0 at d^2 = 16.
#include <vector>

#include "io/image.h"

namespace auface::frontend {

struct SkinModel {
  double mean[3] = {0, 0, 0};
  double inv_cov[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  int64_t samples = 0;  // pixels the final fit used
};

// InputError when the outline holds too few pixels (under 50) to fit a model.
SkinModel fit_skin_model(const io::Image& img, const std::vector<float>& lm68);
// [H, W] in [0, 1].
std::vector<float> skin_mask(const io::Image& img, const SkinModel& m);
std::vector<float> skin_mask(const io::Image& img, const std::vector<float>& lm68);

// Whether (x, y) lies inside the closed polygon `poly` ([n, 2]; even-odd rule).
bool inside_polygon(const std::vector<float>& poly, double x, double y);

}  // namespace auface::frontend
