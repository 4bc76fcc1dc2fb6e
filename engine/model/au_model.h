#pragma once
// The AU part of the face model (paper Sec. 3.1 Eq. 5, Sec. 3.3 L_G, Sec. 4): which
// expression shapes make each AU's template B_au^0[k], how its mask W_k is made, and the
// albedo model (Eq. 2). Shared by the ICT import, the BFM transfer and the test model.
#include <string>
#include <utility>
#include <vector>

#include "model/face_model.h"

namespace auface::model {

struct AuSpec {
  int facs;
  std::string name;
  std::vector<std::pair<std::string, float>> shapes;  // expression shape name, weight
  std::string note;
};

// ICT-FaceKit's FACS table (its README), plus AU23, which that table lacks (see the note).
const std::vector<AuSpec>& ict_au_table();
// The 12 AUs BP4D annotates: 1, 2, 4, 6, 7, 10, 12, 14, 15, 17, 23, 24.
const std::vector<int>& bp4d_aus();

struct MaskOptions {
  // A vertex is inside the AU's core region when its template displacement is at least
  // `threshold` times the template's largest displacement.
  float threshold = 0.3f;
  // Outside the core the mask falls off as exp(-d^2 / (2 sigma^2)) with d the distance to the
  // core along the surface (model units: cm for ICT), and is 0 beyond 3 sigma.
  float sigma = 0.5f;
};

// W_k from one template displacement field [V, 3] (values in [0, 1]).
std::vector<float> make_mask(const std::vector<float>& displacement, const std::vector<uint32_t>& triangles,
                             const std::vector<float>& positions, int64_t V, const MaskOptions& o);

// Fills au_ids/names/templates/template_weights/masks and template_neutral (= mean) from
// the model's expression basis. Throws InputError naming an AU whose shapes are missing.
void build_au_model(FaceModel& m, const std::vector<int>& aus, const MaskOptions& o,
                    const std::vector<AuSpec>& table = ict_au_table());

struct AlbedoOptions {
  int eigenvectors = 20;  // per colour channel; 0: constant albedo only
  float rgb[3] = {0.60f, 0.45f, 0.37f};
};
// Constant skin albedo plus, per channel, the lowest-frequency eigenvectors of the mesh's
// cotangent Laplacian, scaled so mode k has area-weighted RMS 0.1 / sqrt(1 + k).
void build_albedo(FaceModel& m, const AlbedoOptions& o);

}  // namespace auface::model
