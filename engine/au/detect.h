#pragma once
// 3D AU detection (paper Sec. 4.2): from the expression coefficients alpha, the AU
// probability (Eq. 7), occurrence (p > 0.5) and intensity (alpha itself: 1 = the ICT template's
// full motion of that AU); and the metrics BP4D results are reported with.
#include <string>
#include <vector>

#include "ops/au_losses.h"

namespace auface::au {

struct Detection {
  std::vector<double> probability, intensity;
  std::vector<int> occurrence;
};
Detection detect(const std::vector<float>& alpha, const ops::AuProbability& f);

struct AuScore {
  int tp = 0, fp = 0, fn = 0, tn = 0;
  double precision() const;
  double recall() const;
  double f1() const;  // 2 TP / (2 TP + FP + FN); 0 when undefined
};
// predictions and labels [frames, K]; labels other than 0/1 (e.g. 9) are excluded per entry.
// Returns K scores; average_f1() is their mean (the "Avg." column of the paper's Table 5).
std::vector<AuScore> score(const std::vector<int>& predictions, const std::vector<float>& labels, int64_t K);
double average_f1(const std::vector<AuScore>& s);

}  // namespace auface::au
