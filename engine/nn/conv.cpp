#include "nn/conv.h"

#include <algorithm>
#include "nn/layer_util.h"
#include "ops/reduce.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

namespace {

struct ConvPush {  // shaders/conv_params.glsl
  uint32_t N, Cin, H, W, Cout, OH, OW, KH, KW, S, PAD, KK, CKK;
  float inv_kk, inv_kw, inv_ow, inv_w, inv_p, inv_hw;
  uint32_t n_per_z;
};
static_assert(sizeof(ConvPush) == 80);

// Images per z-slice when the batch is folded into a GEMM dimension of `per_image` columns:
// all of them, unless the folded index would reach fdiv()'s limit.
int64_t images_per_slice(const ConvShape& s, int64_t per_image) {
  return std::clamp<int64_t>((kFdivLimit - 1) / per_image, 1, s.N);
}

ConvPush conv_push(const ConvShape& s, int64_t n_per_z) {
  const int64_t KK = s.KH * s.KW;
  auto inv = [](int64_t d) { return float(1.0 / double(d)); };
  return ConvPush{u32(s.N),        u32(s.Cin),  u32(s.H),  u32(s.W),    u32(s.Cout), u32(s.OH()),
                  u32(s.OW()),     u32(s.KH),   u32(s.KW), u32(s.S),    u32(s.P),    u32(KK),
                  u32(s.Cin * KK), inv(KK),     inv(s.KW), inv(s.OW()), inv(s.W),    inv(s.OH() * s.OW()),
                  inv(s.H * s.W),  u32(n_per_z)};
}

}  // namespace

std::string ConvShape::describe() const {
  return "N" + std::to_string(N) + " " + std::to_string(Cin) + "x" + std::to_string(H) + "x" + std::to_string(W) +
         " -> " + std::to_string(Cout) + " k" + std::to_string(KH) + (KH == KW ? "" : "x" + std::to_string(KW)) + " s" +
         std::to_string(S) + " p" + std::to_string(P);
}

void check_conv(const ConvShape& s) {
  if (s.N < 1 || s.Cin < 1 || s.H < 1 || s.W < 1 || s.Cout < 1 || s.KH < 1 || s.KW < 1 || s.S < 1 || s.P < 0 ||
      s.OH() < 1 || s.OW() < 1)
    throw InputError("conv: invalid shape " + s.describe());
  if (s.S > 8 || s.N * s.S * s.S > 65535 || s.H * s.W >= kFdivLimit || s.OH() * s.OW() >= kFdivLimit ||
      std::max(s.Cin, s.Cout) * s.KH * s.KW >= kFdivLimit)
    throw InputError("conv: shape " + s.describe() + " is beyond the kernels' index range (2^21 per image)");
}

void conv_forward(vk::Recorder& rec, const ConvShape& s, const Tensor& x, const Tensor& w, const Tensor& y) {
  check_conv(s);
  require(x, s.x_shape(), "conv", "x");
  require(w, s.w_shape(), "conv", "weight");
  require(y, s.y_shape(), "conv", "y");
  const int64_t per = images_per_slice(s, s.OH() * s.OW());
  const vk::Groups g{u32(ceil_div(per * s.OH() * s.OW(), 64)), u32(ceil_div(s.Cout, 64)), u32(ceil_div(s.N, per))};
  rec.dispatch(rec.context().kernel("conv_fwd"), {x, w, y}, conv_push(s, per), g, "conv_fwd " + s.describe());
}

void conv_backward_input(vk::Recorder& rec, const ConvShape& s, const Tensor& dy, const Tensor& w, const Tensor& dx) {
  check_conv(s);
  require(dy, s.y_shape(), "conv backward", "dy");
  require(w, s.w_shape(), "conv backward", "weight");
  require(dx, s.x_shape(), "conv backward", "dx");
  // S x S sub-pixel phases (shaders/conv_dgrad.comp); the grid covers the largest, phase 0.
  const int64_t phase_pixels = int64_t(ceil_div(s.H, s.S) * ceil_div(s.W, s.S));
  const int64_t per = images_per_slice(s, phase_pixels);
  const vk::Groups g{u32(ceil_div(per * phase_pixels, 64)), u32(ceil_div(s.Cin, 64)),
                     u32(ceil_div(s.N, per) * s.S * s.S)};
  rec.dispatch(rec.context().kernel("conv_dgrad"), {dy, w, dx}, conv_push(s, per), g, "conv_dgrad " + s.describe());
}

int64_t conv_wgrad_splits(const ConvShape& s) {
  // Enough workgroups to fill a large GPU (about 256), never more splits than images, and
  // few enough images per split for fdiv().
  const int64_t tiles = ceil_div(s.Cout, 64) * ceil_div(s.Cin * s.KH * s.KW, 64);
  const int64_t want = std::clamp<int64_t>(ceil_div(256, tiles), 1, s.N);
  const int64_t per = std::min(int64_t(ceil_div(s.N, want)), images_per_slice(s, s.OH() * s.OW()));
  return ceil_div(s.N, per);
}

int64_t conv_wgrad_scratch_elements(const ConvShape& s) {
  const int64_t splits = conv_wgrad_splits(s);
  return splits == 1 ? 0 : splits * s.Cout * s.Cin * s.KH * s.KW;
}

Tensor make_conv_wgrad_scratch(vk::Context& ctx, const ConvShape& s) {
  return Tensor::empty(ctx, {std::max<int64_t>(1, conv_wgrad_scratch_elements(s))}, DType::f32, "conv wgrad splits");
}

void conv_backward_weight(vk::Recorder& rec, const ConvShape& s, const Tensor& dy, const Tensor& x, const Tensor& dw,
                          const Tensor& scratch) {
  check_conv(s);
  require(dy, s.y_shape(), "conv weight gradient", "dy");
  require(x, s.x_shape(), "conv weight gradient", "x");
  require(dw, s.w_shape(), "conv weight gradient", "dw");
  const int64_t splits = conv_wgrad_splits(s), ckk = s.Cin * s.KH * s.KW;
  const ConvPush p = conv_push(s, ceil_div(s.N, splits));
  const int64_t used = ceil_div(s.N, int64_t(p.n_per_z));
  const vk::Groups g{u32(ceil_div(ckk, 64)), u32(ceil_div(s.Cout, 64)), u32(used)};
  const auto& k = rec.context().kernel("conv_wgrad");
  if (used == 1) {
    rec.dispatch(k, {dy, x, dw}, p, g, "conv_wgrad " + s.describe());
    return;
  }
  if (!scratch.defined() || scratch.dtype() != DType::f32 || scratch.numel() < used * s.Cout * ckk)
    throw InputError("conv weight gradient: scratch " + scratch.describe() + " needs " +
                     std::to_string(conv_wgrad_scratch_elements(s)) + " floats");
  const Tensor part = scratch.view(0, {used, s.Cout * ckk});
  rec.dispatch(k, {dy, x, part}, p, g, "conv_wgrad " + s.describe());
  ops::sum_rows(rec, part, used, dw, "conv_wgrad/sum_splits");
}

namespace ref {

Vec conv_forward(const ConvShape& s, const Vec& x, const Vec& w) {
  const int64_t OH = s.OH(), OW = s.OW();
  Vec y(static_cast<size_t>(s.N * s.Cout * OH * OW), 0.0);
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t co = 0; co < s.Cout; ++co)
      for (int64_t oh = 0; oh < OH; ++oh)
        for (int64_t ow = 0; ow < OW; ++ow) {
          double acc = 0;
          for (int64_t ci = 0; ci < s.Cin; ++ci)
            for (int64_t kh = 0; kh < s.KH; ++kh)
              for (int64_t kw = 0; kw < s.KW; ++kw) {
                const int64_t ih = oh * s.S - s.P + kh, iw = ow * s.S - s.P + kw;
                if (ih < 0 || iw < 0 || ih >= s.H || iw >= s.W) continue;
                acc += w[((co * s.Cin + ci) * s.KH + kh) * s.KW + kw] * x[((n * s.Cin + ci) * s.H + ih) * s.W + iw];
              }
          y[((n * s.Cout + co) * OH + oh) * OW + ow] = acc;
        }
  return y;
}

void conv_backward(const ConvShape& s, const Vec& x, const Vec& w, const Vec& dy, Vec& dx, Vec& dw) {
  const int64_t OH = s.OH(), OW = s.OW();
  dx.assign(x.size(), 0.0);
  dw.assign(w.size(), 0.0);
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t co = 0; co < s.Cout; ++co)
      for (int64_t oh = 0; oh < OH; ++oh)
        for (int64_t ow = 0; ow < OW; ++ow) {
          const double g = dy[((n * s.Cout + co) * OH + oh) * OW + ow];
          for (int64_t ci = 0; ci < s.Cin; ++ci)
            for (int64_t kh = 0; kh < s.KH; ++kh)
              for (int64_t kw = 0; kw < s.KW; ++kw) {
                const int64_t ih = oh * s.S - s.P + kh, iw = ow * s.S - s.P + kw;
                if (ih < 0 || iw < 0 || ih >= s.H || iw >= s.W) continue;
                const size_t wi = ((co * s.Cin + ci) * s.KH + kh) * s.KW + kw,
                             xi = ((n * s.Cin + ci) * s.H + ih) * s.W + iw;
                dx[xi] += g * w[wi];
                dw[wi] += g * x[xi];
              }
        }
}

}  // namespace ref

}  // namespace auface::nn
