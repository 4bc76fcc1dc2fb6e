#include "render/coefficients.h"

#include "vk/context.h"

namespace auface::render {

namespace {
constexpr const char* kNames[kGroups] = {"pose", "beta", "eta", "alpha", "delta", "gamma"};
}

const char* group_name(Group g) { return kNames[int(g)]; }

Group group_from_name(const std::string& name) {
  for (int g = 0; g < kGroups; ++g)
    if (name == kNames[g]) return Group(g);
  throw InputError("coefficients: unknown group '" + name + "' (known: pose, beta, eta, alpha, delta, gamma)");
}

CoefficientLayout coefficient_layout(const model::FaceModel& m, int64_t batch, int64_t align_floats) {
  if (batch < 1) throw InputError("coefficients: the batch must hold at least one face");
  if (align_floats < 1) throw Error("coefficients: alignment must be >= 1 float");
  CoefficientLayout l;
  l.B = batch, l.N = m.identity_modes(), l.K = m.au_count(), l.M = m.expression_shapes(), l.A = m.albedo_modes();
  l.width = {ops::kPoseParams, l.N, l.K * l.M, l.K, l.A, kLightParams};
  int64_t at = 0;
  for (int g = 0; g < kGroups; ++g) {
    at = (at + align_floats - 1) / align_floats * align_floats;
    l.offset[size_t(g)] = at;
    at += batch * l.width[size_t(g)];
  }
  l.size = at;
  return l;
}

CoefficientLayout coefficient_layout(vk::Context& ctx, const model::FaceModel& m, int64_t batch) {
  const int64_t bytes = std::max<int64_t>(4, int64_t(ctx.caps().min_storage_buffer_offset_alignment));
  return coefficient_layout(m, batch, (bytes + 3) / 4);
}

Coefficients Coefficients::views(const Tensor& flat, const CoefficientLayout& l, const std::string& prefix) {
  if (flat.dtype() != DType::f32 || flat.numel() < l.size)
    throw Error("coefficients: " + flat.describe() + " is smaller than its layout (" + std::to_string(l.size) +
                " floats)");
  auto v = [&](Group g, Shape s) { return flat.view(l.offset_of(g), std::move(s), prefix + group_name(g)); };
  return Coefficients{v(Group::Pose, {l.B, ops::kPoseParams}),
                      v(Group::Beta, {l.B, l.N}),
                      v(Group::Eta, {l.B, l.K, l.M}),
                      v(Group::Alpha, {l.B, l.K}),
                      v(Group::Delta, {l.B, l.A}),
                      v(Group::Gamma, {l.B, 3, ops::kShCoefficients})};
}

const Tensor& Coefficients::operator[](Group g) const {
  switch (g) {
    case Group::Pose: return pose;
    case Group::Beta: return beta;
    case Group::Eta: return eta;
    case Group::Alpha: return alpha;
    case Group::Delta: return delta;
    case Group::Gamma: break;
  }
  return gamma;
}

}  // namespace auface::render
