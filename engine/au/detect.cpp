#include "au/detect.h"

#include <cstdio>

#include "error.h"
#include "io/csv.h"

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

std::string csv_header(const std::vector<int32_t>& au_ids) {
  std::string h = "name,face_id,success";
  for (const char* kind : {"_r", "_c", "_p"})
    for (int32_t id : au_ids) {
      char buf[16];
      std::snprintf(buf, sizeof buf, ",AU%02d%s", int(id), kind);
      h += buf;
    }
  return h + "\n";
}

std::string csv_row(const std::string& name, int face_id, const Detection* d, size_t aus) {
  std::string row = io::csv_cell(name) + "," + std::to_string(face_id) + "," + (d ? "1" : "0");
  char buf[32];
  for (int kind = 0; kind < 3; ++kind)
    for (size_t k = 0; k < aus; ++k) {
      if (!d) {
        row += ",";
        continue;
      }
      if (kind == 0) std::snprintf(buf, sizeof buf, ",%.4f", d->intensity.at(k));
      if (kind == 1) std::snprintf(buf, sizeof buf, ",%d", d->occurrence.at(k));
      if (kind == 2) std::snprintf(buf, sizeof buf, ",%.4f", d->probability.at(k));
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
