#include "ops/losses.h"

#include <algorithm>
#include <cmath>

#include "ops/reduce.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

std::vector<float> landmark_weights(const std::string& preset) {
  std::vector<float> w(68, 1.0f);
  if (preset == "uniform") return w;
  if (preset == "deep3d" || preset == "deep3d-inner") {  // Deep3DFaceRecon_pytorch's landmark weighting
    for (int i = 28; i <= 30; ++i) w[i] = 20.0f;
    for (int i = 60; i <= 67; ++i) w[i] = 20.0f;
    // -inner: without the jaw contour 0-16, which detectors put on the silhouette where the
    // model's contour landmarks are fixed vertices (docs/fit.md measures what that costs).
    if (preset == "deep3d-inner")
      for (int i = 0; i <= 16; ++i) w[i] = 0.0f;
    return w;
  }
  throw InputError("landmark weights '" + preset + "' unknown (use uniform, deep3d or deep3d-inner)");
}

void landmark_loss(vk::Recorder& rec, const Tensor& X, const Tensor& landmarks, const Tensor& target,
                   const Tensor& weights, float lambda, const Tensor& gX, const Tensor& img_loss, const Tensor& loss) {
  if (X.rank() != 3) throw InputError("landmark_loss: " + X.describe() + " must be [B, V, 3]");
  const int64_t B = X.dim(0), V = X.dim(1), L = target.rank() == 3 ? target.dim(1) : 0;
  X.expect({B, V, 3}, DType::f32);
  // One vertex list for every image, or one per image (contour landmarks follow each pose).
  const bool per_image = landmarks.rank() == 2;
  if (per_image)
    landmarks.expect({B, L}, DType::u32);
  else
    landmarks.expect({L}, DType::u32);
  target.expect({B, L, 2}, DType::f32);
  weights.expect({L}, DType::f32);
  gX.expect({B, V, 3}, DType::f32);
  img_loss.expect({B}, DType::f32);
  loss.expect({1}, DType::f32);
  struct Push {
    uint32_t B, V, L;
    float lambda;
    uint32_t lm_stride;
  };
  static_assert(sizeof(Push) == 20);
  rec.dispatch(rec.context().kernel("landmark_loss"), {X, landmarks, target, weights, gX, img_loss, loss},
               Push{uint32_t(B), uint32_t(V), uint32_t(L), lambda, per_image ? uint32_t(L) : 0u}, vk::Groups{1, 1, 1},
               "landmark_loss");
}

namespace {
// The squares, padded to 64 elements so the sum's scratch view stays aligned, then the sum's scratch.
int64_t l2_reg_scratch_elements(int64_t numel) { return (numel + 63) / 64 * 64 + sum_scratch_elements(numel); }
// photo_loss.comp's partial sums, one per invocation of 4 pixels (a multiple of 256: mask sums,
// then loss terms), the mask sum (padded to 64), then the scratch of their sums.
int64_t photo_parts(int64_t pixels) { return (pixels + 1023) / 1024 * 256; }
int64_t photo_scratch_elements(int64_t pixels) {
  return 2 * photo_parts(pixels) + 64 + sum_scratch_elements(photo_parts(pixels));
}
}  // namespace

Tensor make_l2_reg_scratch(vk::Context& ctx, int64_t numel) {
  return Tensor::empty(ctx, {l2_reg_scratch_elements(numel)}, DType::f32, "l2_reg scratch");
}

Tensor make_photo_scratch(vk::Context& ctx, int64_t pixels) {
  return Tensor::empty(ctx, {photo_scratch_elements(pixels)}, DType::f32, "photometric_loss scratch");
}

void l2_reg(vk::Recorder& rec, const Tensor& x, float lambda, const Tensor& g, const Tensor& loss,
            const Tensor& scratch) {
  if (x.rank() < 1 || x.dim(0) < 1) throw InputError("l2_reg: " + x.describe() + " must be [B, ...]");
  if (g.numel() != x.numel() || g.dtype() != DType::f32 || x.dtype() != DType::f32)
    throw InputError("l2_reg: gradient " + g.describe() + " does not match " + x.describe());
  loss.expect({1}, DType::f32);
  const int64_t n = x.numel();
  if (scratch.numel() < l2_reg_scratch_elements(n))
    throw InputError("l2_reg: scratch " + scratch.describe() + " is too small: make it with make_l2_reg_scratch(" +
                     std::to_string(n) + ")");
  const int64_t sq_n = (n + 63) / 64 * 64;
  const Tensor sq = scratch.view(0, {n});
  const Tensor rest = scratch.view(sq_n, {sum_scratch_elements(n)});
  struct Push {
    uint32_t n;
    float scale;
  };
  const float scale = lambda / static_cast<float>(x.dim(0));
  rec.dispatch(rec.context().kernel("l2_reg"), {x, g, sq}, Push{uint32_t(n), scale},
               vk::groups_1d(rec.context(), vk::ceil_div(n, 256)), "l2_reg");
  sum(rec, sq, loss, rest);
}

void photometric_loss(vk::Recorder& rec, const Tensor& rendered, const Tensor& target, const Tensor& mask,
                      const Tensor& rast, float lambda, const Tensor& grad, const Tensor& loss, const Tensor& scratch) {
  if (rendered.rank() != 4) throw InputError("photometric_loss: " + rendered.describe() + " must be [B, H, W, 3]");
  const int64_t B = rendered.dim(0), H = rendered.dim(1), W = rendered.dim(2), n = B * H * W;
  rendered.expect({B, H, W, 3}, DType::f32);
  target.expect({B, H, W, 3}, DType::f32);
  mask.expect({B, H, W}, DType::f32);
  rast.expect({B, H, W, 4}, DType::f32);
  grad.expect({B, H, W, 3}, DType::f32);
  loss.expect({1}, DType::f32);
  if (scratch.numel() < photo_scratch_elements(n))
    throw InputError("photometric_loss: scratch " + scratch.describe() +
                     " is too small: make it with make_photo_scratch(" + std::to_string(n) + ")");
  const int64_t P = photo_parts(n);
  const Tensor part_mask = scratch.view(0, {P}), part_loss = scratch.view(P, {P}), asum = scratch.view(2 * P, {1}),
               rest = scratch.view(2 * P + 64, {sum_scratch_elements(P)});
  struct Push {
    uint32_t n, parts, mode;
    float lambda;
  };
  vk::Context& ctx = rec.context();
  const auto& k = ctx.kernel("photo_loss");
  const vk::Groups g = vk::groups_1d(ctx, uint64_t(P / 256));
  // Two passes over the pixels: the mask's sum normalises every pixel's term and gradient.
  rec.dispatch(k, {rendered, target, mask, rast, asum, part_mask, grad}, Push{uint32_t(n), uint32_t(P), 0, lambda}, g,
               "photo/mask");
  sum(rec, part_mask, asum, rest);
  rec.dispatch(k, {rendered, target, mask, rast, asum, part_loss, grad}, Push{uint32_t(n), uint32_t(P), 1, lambda}, g,
               "photo/loss");
  sum(rec, part_loss, loss, rest);
}

namespace ref {

double photometric_loss(const std::vector<double>& rendered, const std::vector<double>& target,
                        const std::vector<double>& mask, const std::vector<double>& rast, double lambda,
                        std::vector<double>& grad) {
  const size_t n = mask.size();
  double asum = 0;
  for (size_t i = 0; i < n; ++i) asum += rast[4 * i + 3] > 0 ? mask[i] : 0.0;
  const double norm = lambda / std::max(asum, 1.0);
  grad.assign(3 * n, 0.0);
  double loss = 0;
  for (size_t i = 0; i < n; ++i) {
    const double A = rast[4 * i + 3] > 0 ? mask[i] : 0.0;
    double d[3], dd = 0;
    for (int c = 0; c < 3; ++c) {
      d[c] = rendered[3 * i + c] - target[3 * i + c];
      dd += d[c] * d[c];
    }
    const double l = std::sqrt(dd + 1e-8);
    loss += norm * A * l;
    for (int c = 0; c < 3; ++c) grad[3 * i + c] = norm * A * d[c] / l;
  }
  return loss;
}

double landmark_loss(int64_t B, int64_t V, const std::vector<double>& X, const std::vector<uint32_t>& lm,
                     const std::vector<double>& target, const std::vector<double>& w, double lambda,
                     std::vector<double>& gX) {
  const int64_t L = static_cast<int64_t>(w.size());
  if (lm.size() != size_t(L) && lm.size() != size_t(B * L))
    throw InputError("ref::landmark_loss: " + std::to_string(lm.size()) + " landmark vertices for " +
                     std::to_string(L) + " weights and " + std::to_string(B) + " images");
  const int64_t stride = lm.size() == size_t(L) ? 0 : L;
  double wsum = 0;
  for (double x : w) wsum += x;
  gX.assign(static_cast<size_t>(B * V * 3), 0.0);
  double loss = 0;
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < L; ++i) {
      const size_t o = (b * V + lm[size_t(b * stride + i)]) * 3, q = (b * L + i) * 2;
      const double dx = X[o] - target[q], dy = X[o + 1] - target[q + 1];
      loss += lambda / (B * wsum) * w[i] * (dx * dx + dy * dy);
      gX[o] += lambda / (B * wsum) * 2 * w[i] * dx;
      gX[o + 1] += lambda / (B * wsum) * 2 * w[i] * dy;
    }
  return loss;
}

}  // namespace ref

}  // namespace auface::ops
