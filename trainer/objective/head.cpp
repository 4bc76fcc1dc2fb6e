#include "objective/head.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "render/coefficients.h"
#include "render/face_params.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::objective {

FaceHead::FaceHead(vk::Context& ctx, const model::FaceModel& m, int64_t image_size, int64_t batch, AlphaBounds alpha)
    : B_(batch), alpha_(alpha) {
  if (batch < 1) throw InputError("face head: batch must be positive");
  if (!std::isfinite(alpha.lower) || std::isnan(alpha.upper) || !(alpha.upper > alpha.lower))
    throw InputError("face head: the AU intensities' bounds must be finite with lower < upper (got " +
                     std::to_string(alpha.lower) + ", " + std::to_string(alpha.upper) + ")");
  const render::FaceParams base = render::default_params(m, image_size);
  struct Spec {
    const char* name;
    const std::vector<float>* base;
    std::vector<float> scale, kind;
  };
  const float tscale = float(image_size) / 4;
  std::vector<Spec> specs = {
      {"pose", &base.pose, {1, 1, 1, 1, tscale, tscale}, {0, 0, 0, 1, 0, 0}},
      {"beta", &base.beta, std::vector<float>(base.beta.size(), 1.0f), {}},
      {"eta", &base.eta, std::vector<float>(base.eta.size(), 0.1f), {}},
      {"alpha", &base.alpha, std::vector<float>(base.alpha.size(), 1.0f), std::vector<float>(base.alpha.size(), 2.0f)},
      {"delta", &base.delta, std::vector<float>(base.delta.size(), 1.0f), {}},
      {"gamma", &base.gamma, std::vector<float>(base.gamma.size(), 1.0f), {}},
  };
  // Decoded groups in the coefficient layout the objective reads (aligned group offsets).
  layout_ = render::coefficient_layout(ctx, m, batch);
  for (size_t g = 0; g < specs.size(); ++g) {
    const Spec& s = specs[g];
    const int64_t w = int64_t(s.base->size());
    if (s.name != std::string(render::group_name(render::Group(g))) || w != layout_.width[g])
      throw Error("face head: group " + std::string(s.name) + " does not match the coefficient layout");
    groups_.push_back(Group{s.name, R_, w, layout_.offset[g]});
    for (int64_t j = 0; j < w; ++j) {
      cols_.push_back((*s.base)[j]);
      cols_.push_back(s.scale[j]);
      cols_.push_back(s.kind.empty() ? 0.0f : s.kind[j]);
      cols_.push_back(float(g));
    }
    R_ += w;
  }
  params_ = Tensor::empty(ctx, {layout_.size}, DType::f32, "head params");
  params_.fill(0.0f);
  dparams_ = Tensor::empty(ctx, {layout_.size}, DType::f32, "head params gradient");
  dparams_.fill(0.0f);
  col_ = Tensor::from<float>(ctx, cols_, {R_, 4}, "head columns");
  std::vector<uint32_t> grp;
  for (const auto& g : groups_) grp.insert(grp.end(), {uint32_t(g.first), uint32_t(g.width), uint32_t(g.offset), 0u});
  grp_ = Tensor::from<uint32_t>(ctx, grp, {int64_t(groups_.size()), 4}, "head groups");
}

Tensor FaceHead::group(const std::string& name) const {
  for (const auto& g : groups_)
    if (g.name == name) return params_.view(g.offset, {B_, g.width}, name);
  throw InputError("face head: no group '" + name + "'");
}

Tensor FaceHead::group_grad(const std::string& name) const {
  for (const auto& g : groups_)
    if (g.name == name) return dparams_.view(g.offset, {B_, g.width}, "d " + name);
  throw InputError("face head: no group '" + name + "'");
}

namespace {
struct HeadPush {
  uint32_t B, R, mode;
  float lo, hi;
};
}  // namespace

void FaceHead::record_decode(vk::Recorder& rec, const Tensor& raw) const {
  raw.expect({B_, R_}, DType::f32);
  rec.dispatch(rec.context().kernel("head_decode"), {raw, params_, dparams_, col_, grp_},
               HeadPush{uint32_t(B_), uint32_t(R_), 0, alpha_.lower, alpha_.upper},
               vk::groups_1d(rec.context(), vk::ceil_div(B_ * R_, 256)), "head/decode");
}

void FaceHead::record_backward(vk::Recorder& rec, const Tensor& raw, const Tensor& graw) const {
  raw.expect({B_, R_}, DType::f32);
  graw.expect({B_, R_}, DType::f32);
  rec.dispatch(rec.context().kernel("head_decode"), {raw, dparams_, graw, col_, grp_},
               HeadPush{uint32_t(B_), uint32_t(R_), 1, alpha_.lower, alpha_.upper},
               vk::groups_1d(rec.context(), vk::ceil_div(B_ * R_, 256)), "head/backward");
}

std::vector<float> FaceHead::decode_row(const std::vector<float>& raw) const {
  if (int64_t(raw.size()) != R_) throw InputError("face head: a row has " + std::to_string(R_) + " values");
  std::vector<float> out(raw.size());
  for (int64_t j = 0; j < R_; ++j) {
    const float base = cols_[4 * j], scale = cols_[4 * j + 1], kind = cols_[4 * j + 2];
    const float lin = base + scale * raw[j];
    out[j] = kind == 1   ? base * std::exp(scale * raw[j])
             : kind == 2 ? std::clamp(lin, alpha_.lower, alpha_.upper)
                         : lin;
  }
  return out;
}

std::vector<float> FaceHead::backward_row(const std::vector<float>& raw, const std::vector<float>& d) const {
  if (int64_t(raw.size()) != R_ || int64_t(d.size()) != R_)
    throw InputError("face head: a row has " + std::to_string(R_) + " values");
  std::vector<float> g(raw.size());
  for (int64_t j = 0; j < R_; ++j) {
    const float base = cols_[4 * j], scale = cols_[4 * j + 1], kind = cols_[4 * j + 2], lin = base + scale * raw[j];
    const bool held = kind == 2 && ((lin < alpha_.lower && d[j] > 0) || (lin > alpha_.upper && d[j] < 0));
    g[j] = kind == 1 ? d[j] * scale * base * std::exp(scale * raw[j]) : held ? 0.0f : d[j] * scale;
  }
  return g;
}

}  // namespace auface::objective
