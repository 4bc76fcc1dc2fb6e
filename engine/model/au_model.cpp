#include "model/au_model.h"

#include <algorithm>
#include <cmath>

#include "error.h"
#include "model/mesh.h"

namespace auface::model {

const std::vector<AuSpec>& ict_au_table() {
  static const std::vector<AuSpec> table = {
      {1, "Inner brow raiser", {{"browInnerUp_L", 1}, {"browInnerUp_R", 1}}, ""},
      {2, "Outer brow raiser", {{"browOuterUp_L", 1}, {"browOuterUp_R", 1}}, ""},
      {4, "Brow lowerer", {{"browDown_L", 1}, {"browDown_R", 1}}, ""},
      {5, "Upper lid raiser", {{"eyeWide_L", 1}, {"eyeWide_R", 1}}, ""},
      {6, "Cheek raiser", {{"cheekSquint_L", 1}, {"cheekSquint_R", 1}}, ""},
      {7, "Lid tightener", {{"eyeSquint_L", 1}, {"eyeSquint_R", 1}}, ""},
      {9, "Nose wrinkler", {{"noseSneer_L", 1}, {"noseSneer_R", 1}}, ""},
      {10, "Upper lip raiser", {{"mouthShrugUpper", 1}}, ""},
      {11, "Nasolabial deepener", {{"mouthUpperUp_L", 1}, {"mouthUpperUp_R", 1}}, ""},
      {12, "Lip corner puller", {{"mouthSmile_L", 1}, {"mouthSmile_R", 1}}, ""},
      {14, "Dimpler", {{"mouthDimple_L", 1}, {"mouthDimple_R", 1}}, ""},
      {15, "Lip corner depressor", {{"mouthFrown_L", 1}, {"mouthFrown_R", 1}}, ""},
      {16, "Lower lip depressor", {{"mouthLowerDown_L", 1}, {"mouthLowerDown_R", 1}}, ""},
      {17, "Chin raiser", {{"mouthShrugLower", 1}}, ""},
      {18, "Lip pucker", {{"mouthPucker", 1}}, ""},
      {20, "Lip stretcher", {{"mouthStretch_L", 1}, {"mouthStretch_R", 1}}, ""},
      {22, "Lip funneler", {{"mouthFunnel", 1}}, ""},
      {23,
       "Lip tightener",
       {{"mouthPress_L", 0.5f}, {"mouthPress_R", 0.5f}, {"mouthRollUpper", 0.5f}, {"mouthRollLower", 0.5f}},
       "auface's choice (ICT's table has no AU23): orbicularis oris tightens the lips and thins their red "
       "part; half of the lip press (tension, shared with AU24) plus half of the roll-in of both lips "
       "(the thinning), without AU24's full pressing together or AU28's full suck"},
      {24, "Lip pressor", {{"mouthPress_L", 1}, {"mouthPress_R", 1}}, ""},
      {25,
       "Lips part",
       {{"mouthUpperUp_L", 0.5f}, {"mouthUpperUp_R", 0.5f}, {"mouthLowerDown_L", 0.5f}, {"mouthLowerDown_R", 0.5f}},
       "auface's choice (ICT's table has no AU25): the lips parted with the jaw at rest -- half of the "
       "upper lip's raise and half of the lower lip's drop, without AU10's or AU16's full motion"},
      {26, "Jaw drop", {{"jawOpen", 1}}, "auface's choice: ICT's jaw opening, which parts the lips as well"},
      {27, "Mouth stretch", {{"jawOpen", 1}}, ""},
      {28, "Lip suck", {{"mouthRollLower", 1}, {"mouthRollUpper", 1}}, ""},
      {29, "Jaw thrust", {{"jawForward", 1}}, ""},
      {33, "Cheek blow", {{"cheekPuff_L", 1}, {"cheekPuff_R", 1}}, ""},
      {45, "Blink", {{"eyeBlink_L", 1}, {"eyeBlink_R", 1}}, ""},
      {61, "Eyes turn left", {{"eyeLookOut_L", 1}, {"eyeLookIn_R", 1}}, ""},
      {62, "Eyes turn right", {{"eyeLookOut_R", 1}, {"eyeLookIn_L", 1}}, ""},
      {63, "Eyes up", {{"eyeLookUp_L", 1}, {"eyeLookUp_R", 1}}, ""},
      {64, "Eyes down", {{"eyeLookDown_L", 1}, {"eyeLookDown_R", 1}}, ""},
  };
  return table;
}

const std::vector<int>& bp4d_aus() {
  static const std::vector<int> aus = {1, 2, 4, 6, 7, 10, 12, 14, 15, 17, 23, 24};
  return aus;
}

std::vector<float> make_mask(const std::vector<float>& disp, const std::vector<uint32_t>& triangles,
                             const std::vector<float>& positions, int64_t V, const MaskOptions& o) {
  if (!(o.threshold > 0 && o.threshold < 1)) throw InputError("mask threshold must be in (0, 1)");
  if (!(o.sigma > 0)) throw InputError("mask sigma must be positive");
  std::vector<float> mag(static_cast<size_t>(V));
  float peak = 0;
  for (int64_t v = 0; v < V; ++v) {
    mag[v] =
        std::sqrt(disp[3 * v] * disp[3 * v] + disp[3 * v + 1] * disp[3 * v + 1] + disp[3 * v + 2] * disp[3 * v + 2]);
    peak = std::max(peak, mag[v]);
  }
  std::vector<float> w(static_cast<size_t>(V), 0.0f);
  if (peak <= 0) return w;
  std::vector<uint32_t> core;
  for (int64_t v = 0; v < V; ++v)
    if (mag[v] >= o.threshold * peak) core.push_back(static_cast<uint32_t>(v));
  const auto d = surface_distance(edge_adjacency(triangles, positions, V), core);
  for (int64_t v = 0; v < V; ++v) {
    if (d[v] > 3 * o.sigma) continue;
    w[v] = static_cast<float>(std::exp(-0.5 * double(d[v]) * d[v] / (double(o.sigma) * o.sigma)));
  }
  return w;
}

void build_au_model(FaceModel& m, const std::vector<int>& aus, const MaskOptions& o, const std::vector<AuSpec>& table) {
  const int64_t V = m.vertices;
  const size_t M = m.exp_names.size(), V3 = static_cast<size_t>(V) * 3;
  m.au_ids.clear();
  m.au_names.clear();
  m.au_masks.clear();
  m.au_templates.clear();
  m.au_template_weights.clear();
  for (int facs : aus) {
    auto spec = std::find_if(table.begin(), table.end(), [&](const AuSpec& s) { return s.facs == facs; });
    if (spec == table.end()) {
      std::string known;
      for (auto& s : table) known += (known.empty() ? "" : ", ") + std::to_string(s.facs);
      throw InputError("AU" + std::to_string(facs) + " is not in the AU table (known: " + known + ")");
    }
    if (std::find(m.au_ids.begin(), m.au_ids.end(), facs) != m.au_ids.end())
      throw InputError("AU" + std::to_string(facs) + " is listed twice");
    std::vector<float> weights(M, 0.0f), tmpl(V3, 0.0f);
    for (auto& [shape, wgt] : spec->shapes) {
      auto it = std::find(m.exp_names.begin(), m.exp_names.end(), shape);
      if (it == m.exp_names.end())
        throw InputError("AU" + std::to_string(facs) + " needs the expression shape '" + shape +
                         "', which the model does not have");
      const size_t e = static_cast<size_t>(it - m.exp_names.begin());
      weights[e] += wgt;
      for (size_t i = 0; i < V3; ++i) tmpl[i] += wgt * m.exp_basis[e * V3 + i];
    }
    for (size_t k = 0; k < m.au_ids.size(); ++k)
      if (std::equal(weights.begin(), weights.end(), m.au_template_weights.begin() + long(k * M)))
        throw InputError("AU" + std::to_string(m.au_ids[k]) + " and AU" + std::to_string(facs) +
                         " are the same combination of the model's expression shapes (their intensities could not "
                         "be told apart): list one of them");
    const auto mask = make_mask(tmpl, m.triangles, m.mean, V, o);
    m.au_ids.push_back(facs);
    m.au_names.push_back(spec->name);
    m.au_masks.insert(m.au_masks.end(), mask.begin(), mask.end());
    m.au_templates.insert(m.au_templates.end(), tmpl.begin(), tmpl.end());
    m.au_template_weights.insert(m.au_template_weights.end(), weights.begin(), weights.end());
  }
  m.template_neutral = m.mean;
  m.mask_threshold = o.threshold;
  m.mask_sigma = o.sigma;
}

void build_albedo(FaceModel& m, const AlbedoOptions& o) {
  const int64_t V = m.vertices;
  m.albedo_mean.resize(static_cast<size_t>(V) * 3);
  for (int64_t v = 0; v < V; ++v)
    for (int c = 0; c < 3; ++c) m.albedo_mean[3 * v + c] = o.rgb[c];
  m.albedo_basis.clear();
  m.albedo_kind = "constant";
  if (o.eigenvectors <= 0) return;
  const Eigenbasis eb = laplacian_eigenbasis(m.triangles, m.mean, V, o.eigenvectors);
  // Total area, so that an M-orthonormal phi (integral of phi^2 = 1) has RMS 1 / sqrt(area).
  double area = 0;
  for (size_t t = 0; t + 2 < m.triangles.size(); t += 3) {
    const float* a = &m.mean[3 * m.triangles[t]];
    const float* b = &m.mean[3 * m.triangles[t + 1]];
    const float* c = &m.mean[3 * m.triangles[t + 2]];
    const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    area += 0.5 * std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
  }
  for (int k = 0; k < o.eigenvectors; ++k) {
    const double scale = std::sqrt(area) * 0.1 / std::sqrt(1.0 + k);
    for (int c = 0; c < 3; ++c) {
      const size_t base = m.albedo_basis.size();
      m.albedo_basis.resize(base + static_cast<size_t>(V) * 3, 0.0f);
      for (int64_t v = 0; v < V; ++v)
        m.albedo_basis[base + 3 * v + c] = static_cast<float>(scale * eb.vectors[size_t(k) * V + v]);
    }
  }
  m.albedo_kind = "constant+laplacian-eigenbasis(" + std::to_string(o.eigenvectors) + " per channel)";
}

}  // namespace auface::model
