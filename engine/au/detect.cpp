#include "au/detect.h"

#include "error.h"

namespace auface::au {

Detection detect(const std::vector<float>& alpha, const ops::AuProbability& f) {
  Detection d;
  for (float a : alpha) {
    const double p = f(a);
    d.probability.push_back(p);
    d.occurrence.push_back(p > 0.5 ? 1 : 0);
    d.intensity.push_back(a);
  }
  return d;
}

double AuScore::precision() const { return tp + fp ? double(tp) / (tp + fp) : 0.0; }
double AuScore::recall() const { return tp + fn ? double(tp) / (tp + fn) : 0.0; }
double AuScore::f1() const { return 2 * tp + fp + fn ? 2.0 * tp / (2.0 * tp + fp + fn) : 0.0; }

std::vector<AuScore> score(const std::vector<int>& pred, const std::vector<float>& labels, int64_t K) {
  if (pred.size() != labels.size() || K <= 0 || pred.size() % K)
    throw InputError("AU scores: predictions and labels must both be [frames, K]");
  std::vector<AuScore> s(static_cast<size_t>(K));
  for (size_t i = 0; i < pred.size(); ++i) {
    const float z = labels[i];
    if (!(z == 0.0f || z == 1.0f)) continue;
    AuScore& a = s[i % K];
    if (pred[i] && z == 1.0f) ++a.tp;
    else if (pred[i]) ++a.fp;
    else if (z == 1.0f) ++a.fn;
    else ++a.tn;
  }
  return s;
}

double average_f1(const std::vector<AuScore>& s) {
  double sum = 0;
  for (const auto& a : s) sum += a.f1();
  return s.empty() ? 0.0 : sum / s.size();
}

}  // namespace auface::au
