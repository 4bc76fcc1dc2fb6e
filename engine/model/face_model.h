#pragma once
// The face model a reconstruction needs (paper Eq. 1-3, 5): mean shape, identity and
// expression bases, topology, landmarks, regions, the per-AU masks W_k and templates
// B_au^0[k] with the template neutral B_neu^0, and an albedo model (Eq. 2).
//
// Units are the source model's (ICT-FaceKit: centimetres). Axes: x to the viewer's right
// (the subject's left), y up, z out of the face toward the camera.
//
// Memory layout (also the device layout, see device_model.h): bases are mode-major,
// basis[m][v][c] at ((m * V) + v) * 3 + c, so the assembly kernel's invocation per vertex
// reads consecutive addresses across neighbouring vertices for every mode.
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace auface::model {

inline constexpr int kFormatVersion = 2;  // 2: names as fixed-length strings (1 had variable-length ones)
inline constexpr int kLandmarks = 68;
// The NoW challenge's 7 landmarks as iBUG-68 indices: eye corners, nose tip, mouth corners.
inline constexpr int kNow7[7] = {36, 39, 42, 45, 33, 48, 54};

struct FaceModel {
  // provenance
  std::string name, units = "cm", axes = "x right (subject's left), y up, z toward the camera";
  std::string source, license, notes;

  int64_t vertices = 0;
  std::vector<float> mean;              // [V, 3]
  std::vector<float> id_basis;          // [N_id, V, 3], one standard deviation per mode
  std::vector<float> id_sigma;          // [N_id]: the scale of each mode (1 when the basis is already 1 sigma)
  std::vector<float> exp_basis;         // [M, V, 3] expression displacements (B_exp)
  std::vector<std::string> exp_names;   // [M]
  std::vector<uint32_t> triangles;      // [T, 3], counter-clockwise seen from outside
  std::vector<uint32_t> source_vertex;  // [V]: index of each vertex in the source model
  std::vector<uint32_t> landmarks;      // [68] iBUG / Multi-PIE order
  std::vector<uint32_t> face_region;    // skin vertices for the photometric loss and evaluation

  // AU model (Sec. 3.1, Sec. 4): K AUs
  std::vector<int32_t> au_ids;               // [K] FACS numbers
  std::vector<std::string> au_names;         // [K]
  std::vector<float> au_masks;               // [K, V] W_k in [0, 1]
  std::vector<float> au_templates;           // [K, V, 3] B_au^0[k], displacement from the template neutral
  std::vector<float> au_template_weights;    // [K, M]: B_au^0[k] = sum_m w[k, m] B_exp[m] (initial eta)
  std::vector<float> template_neutral;       // [V, 3] B_neu^0
  float mask_threshold = 0, mask_sigma = 0;  // how the masks were made (masks.h)

  // Albedo (Eq. 2): linear RGB in [0, 1]
  std::string albedo_kind;
  std::vector<float> albedo_mean;   // [V, 3]
  std::vector<float> albedo_basis;  // [N_tex, V, 3]

  int64_t identity_modes() const { return static_cast<int64_t>(id_sigma.size()); }
  int64_t expression_shapes() const { return static_cast<int64_t>(exp_names.size()); }
  int64_t triangle_count() const { return static_cast<int64_t>(triangles.size() / 3); }
  int64_t au_count() const { return static_cast<int64_t>(au_ids.size()); }
  int64_t albedo_modes() const { return vertices ? static_cast<int64_t>(albedo_basis.size() / (vertices * 3)) : 0; }
  int au_index(int facs) const;  // -1 if the model has no such AU

  // Throws auface::InputError naming the first inconsistency (sizes, index ranges, NaN,
  // masks outside [0, 1]). `what` names the model in the message (e.g. its file).
  void validate(const std::string& what) const;
};

// Millimetres per model unit (units "mm", "m", else centimetres: ICT-FaceKit, the test model).
double mm_per_unit(const FaceModel& m);

// `auface model info --json`: counts, AU ids, units, provenance.
nlohmann::json model_info(const FaceModel& m);

// Saves as HDF5 (layout in docs/face-model.md), through a temporary file renamed into place.
void save_model(const FaceModel& m, const std::string& path);
// Loads and validates; errors name the file and the dataset.
FaceModel load_model(const std::string& path);

}  // namespace auface::model
