#pragma once
// The coefficients rho = [pose, beta, eta, alpha, delta, gamma] of a batch of B faces (paper
// Sec. 3.2) in one flat f32 buffer, group-major: group g is one contiguous tensor [B, width_g]
// starting at offset_g, rounded up to the device's storage-buffer alignment so each group
// binds as its own tensor. The fit optimises such a buffer with one AdamW; the network's face
// head decodes into one; the objective reads and differentiates either through the same views.
#include <array>
#include <cstdint>
#include <string>

#include "model/face_model.h"
#include "ops/project.h"
#include "ops/shade.h"
#include "tensor.h"

namespace auface::render {

inline constexpr int kLightParams = ops::kLightCoefficients;  // gamma: 9 SH coefficients per colour channel

enum class Group : int { Pose, Beta, Eta, Alpha, Delta, Gamma };
inline constexpr int kGroups = 6;
const char* group_name(Group g);  // "pose", "beta", "eta", "alpha", "delta", "gamma"
// The group of a name, or an InputError listing the names.
Group group_from_name(const std::string& name);

struct CoefficientLayout {
  int64_t B = 0, N = 0, K = 0, M = 0, A = 0;
  std::array<int64_t, kGroups> width{}, offset{};  // floats per image; first float of each group
  int64_t size = 0;                                // floats in the buffer, padding included
  int64_t width_of(Group g) const { return width[size_t(g)]; }
  int64_t offset_of(Group g) const { return offset[size_t(g)]; }
};
// align_floats: group offsets are multiples of it (>= 1).
CoefficientLayout coefficient_layout(const model::FaceModel& m, int64_t batch, int64_t align_floats);
CoefficientLayout coefficient_layout(vk::Context& ctx, const model::FaceModel& m, int64_t batch);

// Views of one coefficient buffer with the shapes the ops take:
// pose [B,6], beta [B,N], eta [B,K,M], alpha [B,K], delta [B,A], gamma [B,3,9].
struct Coefficients {
  Tensor pose, beta, eta, alpha, delta, gamma;
  static Coefficients views(const Tensor& flat, const CoefficientLayout& l, const std::string& prefix = {});
  const Tensor& operator[](Group g) const;
};

}  // namespace auface::render
