#include "nn/pool.h"

#include "nn/layer_util.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

namespace {

struct PoolPush {  // shaders/pool_params.glsl
  uint32_t planes, H, W, OH, OW, K, S, PAD;
};
PoolPush pool_push(const PoolShape& s) {
  return PoolPush{u32(s.N * s.C), u32(s.H), u32(s.W), u32(s.OH()), u32(s.OW()), u32(s.K), u32(s.S), u32(s.P)};
}

}  // namespace

static void check_pool(const PoolShape& s) {
  if (s.N < 1 || s.C < 1 || s.H < 1 || s.W < 1 || s.K < 1 || s.S < 1 || s.P < 0 || 2 * s.P > s.K || s.OH() < 1 ||
      s.OW() < 1 || s.N * s.C > 65535)
    throw InputError("max pool: invalid shape (N " + std::to_string(s.N) + ", C " + std::to_string(s.C) + ", " +
                     std::to_string(s.H) + "x" + std::to_string(s.W) + ", k" + std::to_string(s.K) + ")");
}

void maxpool_forward(vk::Recorder& rec, const PoolShape& s, const Tensor& x, const Tensor& y, const Tensor& arg) {
  check_pool(s);
  require(x, {s.N, s.C, s.H, s.W}, "max pool", "x");
  require(y, s.y_shape(), "max pool", "y");
  arg.expect({s.N, s.C, s.OH(), s.OW()}, DType::i32);
  rec.dispatch(rec.context().kernel("maxpool_fwd"), {x, y, arg}, pool_push(s),
               vk::Groups{u32(ceil_div(s.OH() * s.OW(), 256)), u32(s.N * s.C), 1}, "maxpool_fwd");
}

void maxpool_backward(vk::Recorder& rec, const PoolShape& s, const Tensor& dy, const Tensor& arg, const Tensor& dx) {
  check_pool(s);
  require(dy, s.y_shape(), "max pool backward", "dy");
  require(dx, {s.N, s.C, s.H, s.W}, "max pool backward", "dx");
  arg.expect({s.N, s.C, s.OH(), s.OW()}, DType::i32);
  rec.dispatch(rec.context().kernel("maxpool_bwd"), {dy, arg, dx}, pool_push(s),
               vk::Groups{u32(ceil_div(s.H * s.W, 256)), u32(s.N * s.C), 1}, "maxpool_bwd");
}

// mode 0: y[plane] = mean of x[plane]; mode 1: dx[plane, i] = dy[plane] / HW.
static void avgpool(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& full, uint32_t mode,
                    const char* label) {
  if (full.rank() != 4) throw InputError(std::string(label) + ": " + full.describe() + " must be [N, C, H, W]");
  require(mode == 0 ? b : a, {full.dim(0), full.dim(1)}, label, "pooled");
  struct Push {
    uint32_t planes, HW, mode;
  };
  const int64_t planes = full.dim(0) * full.dim(1);
  rec.dispatch(rec.context().kernel("avgpool"), {a, b}, Push{u32(planes), u32(full.dim(2) * full.dim(3)), mode},
               vk::groups_1d(rec.context(), ceil_div(mode == 0 ? planes : full.numel(), 256)), label);
}

void avgpool_forward(vk::Recorder& rec, const Tensor& x, const Tensor& y) { avgpool(rec, x, y, x, 0, "avgpool_fwd"); }
void avgpool_backward(vk::Recorder& rec, const Tensor& dy, const Tensor& dx) {
  avgpool(rec, dy, dx, dx, 1, "avgpool_bwd");
}

namespace ref {

Vec maxpool_forward(const PoolShape& s, const Vec& x, std::vector<int32_t>& arg) {
  const int64_t OH = s.OH(), OW = s.OW();
  Vec y(size_t(s.N * s.C * OH * OW));
  arg.assign(y.size(), -1);
  for (int64_t pl = 0; pl < s.N * s.C; ++pl)
    for (int64_t oh = 0; oh < OH; ++oh)
      for (int64_t ow = 0; ow < OW; ++ow) {
        double best = 0;
        int32_t at = -1;
        for (int64_t kh = 0; kh < s.K; ++kh)
          for (int64_t kw = 0; kw < s.K; ++kw) {
            const int64_t ih = oh * s.S - s.P + kh, iw = ow * s.S - s.P + kw;
            if (ih < 0 || iw < 0 || ih >= s.H || iw >= s.W) continue;
            const double v = x[size_t(pl * s.H * s.W + ih * s.W + iw)];
            if (at < 0 || v > best) best = v, at = int32_t(ih * s.W + iw);
          }
        y[size_t((pl * OH + oh) * OW + ow)] = best;
        arg[size_t((pl * OH + oh) * OW + ow)] = at;
      }
  return y;
}

Vec maxpool_backward(const PoolShape& s, const Vec& dy, const std::vector<int32_t>& arg) {
  Vec dx(size_t(s.N * s.C * s.H * s.W), 0.0);
  const int64_t Q = s.OH() * s.OW();
  for (int64_t pl = 0; pl < s.N * s.C; ++pl)
    for (int64_t q = 0; q < Q; ++q) dx[size_t(pl * s.H * s.W + arg[size_t(pl * Q + q)])] += dy[size_t(pl * Q + q)];
  return dx;
}

Vec avgpool_forward(int64_t planes, int64_t hw, const Vec& x) {
  Vec y(size_t(planes), 0.0);
  for (int64_t p = 0; p < planes; ++p) {
    for (int64_t i = 0; i < hw; ++i) y[p] += x[size_t(p * hw + i)];
    y[p] /= double(hw);
  }
  return y;
}

}  // namespace ref

}  // namespace auface::nn
