#include "au/detect.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "error.h"
#include "io/csv.h"

namespace auface::au {

Detection detect(const std::vector<float>& alpha, const ops::AuProbability& f, const std::vector<double>& neutral) {
  if (!neutral.empty() && neutral.size() != alpha.size())
    throw InputError("AU detection: the neutral has " + std::to_string(neutral.size()) + " AUs, the face " +
                     std::to_string(alpha.size()));
  Detection d;
  for (size_t k = 0; k < alpha.size(); ++k) {
    const double a = neutral.empty() ? double(alpha[k]) : std::max(0.0, double(alpha[k]) - neutral[k]);
    const double p = f(float(a));
    d.probability.push_back(p);
    d.occurrence.push_back(p > 0.5 ? 1 : 0);
    d.intensity.push_back(a);
    d.raw.push_back(alpha[k]);
  }
  return d;
}

std::vector<double> person_neutral(const std::vector<std::vector<float>>& alphas, double quantile) {
  if (alphas.empty()) throw InputError("person neutral: no faces");
  if (!(quantile >= 0 && quantile < 1)) throw InputError("person neutral: the quantile must be in [0, 1)");
  const size_t K = alphas[0].size(), n = alphas.size();
  for (const auto& a : alphas)
    if (a.size() != K) throw InputError("person neutral: faces with different numbers of AUs");
  std::vector<double> neutral(K), column(n);
  for (size_t k = 0; k < K; ++k) {
    for (size_t i = 0; i < n; ++i) column[i] = alphas[i][k];
    std::sort(column.begin(), column.end());
    const double at = quantile * double(n - 1);
    const size_t lo = size_t(std::floor(at)), hi = std::min(n - 1, lo + 1);
    neutral[k] = column[lo] + (at - double(lo)) * (column[hi] - column[lo]);
  }
  return neutral;
}

std::string csv_header(const std::vector<int32_t>& au_ids) {
  std::string h = "name,face_id,frame,timestamp,success";
  for (const char* kind : {"_r", "_c", "_p", "_raw"})
    for (int32_t id : au_ids) {
      char buf[16];
      std::snprintf(buf, sizeof buf, ",AU%02d%s", int(id), kind);
      h += buf;
    }
  return h + "\n";
}

std::string csv_row(const CsvKey& key, const Detection* d, size_t aus) {
  char buf[32];
  std::string row = io::csv_cell(key.name) + "," + std::to_string(key.face_id) + ",";
  if (key.frame >= 0) row += std::to_string(key.frame);
  row += ",";
  if (key.timestamp >= 0) {
    std::snprintf(buf, sizeof buf, "%.3f", key.timestamp);
    row += buf;
  }
  row += d ? ",1" : ",0";
  for (int kind = 0; kind < 4; ++kind)
    for (size_t k = 0; k < aus; ++k) {
      if (!d) {
        row += ",";
        continue;
      }
      if (kind == 0) std::snprintf(buf, sizeof buf, ",%.4f", d->intensity.at(k));
      if (kind == 1) std::snprintf(buf, sizeof buf, ",%d", d->occurrence.at(k));
      if (kind == 2) std::snprintf(buf, sizeof buf, ",%.4f", d->probability.at(k));
      if (kind == 3) std::snprintf(buf, sizeof buf, ",%.4f", d->raw.at(k));
      row += buf;
    }
  return row + "\n";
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
    if (pred[i] && z == 1.0f)
      ++a.tp;
    else if (pred[i])
      ++a.fp;
    else if (z == 1.0f)
      ++a.fn;
    else
      ++a.tn;
  }
  return s;
}

double average_f1(const std::vector<AuScore>& s) {
  double sum = 0;
  int64_t defined = 0;
  for (const auto& a : s)
    if (a.tp + a.fp + a.fn > 0) sum += a.f1(), ++defined;
  return defined ? sum / double(defined) : 0.0;
}

}  // namespace auface::au
