#include "nn/layers.h"

#include <algorithm>
#include <cmath>

#include "ops/gemm.h"
#include "ops/reduce.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

const char* norm_name(NormKind k) { return k == NormKind::Group ? "group" : "batch"; }

NormKind norm_kind(const std::string& name) {
  if (name == "batch") return NormKind::Batch;
  if (name == "group") return NormKind::Group;
  throw InputError("'" + name + "' is not a normalisation (batch or group)");
}

using vk::ceil_div;

namespace {

uint32_t u32(int64_t v) { return static_cast<uint32_t>(v); }

void require(const Tensor& t, const Shape& shape, const char* op, const char* what) {
  if (!t.defined()) throw Error(std::string(op) + ": tensor '" + what + "' is undefined");
  if (t.dtype() != DType::f32 || t.numel() != shape_numel(shape))
    throw InputError(std::string(op) + ": " + what + " " + t.describe() + " must be f32 with shape " +
                     shape_str(shape));
}

constexpr int64_t kFdivLimit = int64_t(1) << 21;  // fdiv() in common.glsl is exact below this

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

struct NormPush {  // shaders/norm_params.glsl
  uint32_t N, C, HW, G, units, units_lo, stride_hi, stride_lo, outer, stride_outer, inner;
  float eps, momentum;
  uint32_t training, relu, update_running;
};
static_assert(sizeof(NormPush) == 64);

NormPush norm_push(const NormShape& s, bool training, bool relu, bool update_running) {
  const int64_t HW = s.H * s.W;
  NormPush p{};
  p.N = u32(s.N), p.C = u32(s.C), p.HW = u32(HW);
  if (s.kind == NormKind::Batch) {
    p.G = 0, p.units = u32(s.C), p.units_lo = u32(s.C), p.stride_hi = 0, p.stride_lo = u32(HW);
    p.outer = u32(s.N), p.stride_outer = u32(s.C * HW), p.inner = u32(HW);
  } else {
    const int64_t cg = s.C / s.groups;
    p.G = u32(s.groups), p.units = u32(s.N * s.groups), p.units_lo = u32(s.groups), p.stride_hi = u32(s.C * HW);
    p.stride_lo = u32(cg * HW), p.outer = 1, p.stride_outer = 0, p.inner = u32(cg * HW);
  }
  p.eps = s.eps, p.momentum = s.momentum;
  p.training = training ? 1 : 0, p.relu = relu ? 1 : 0, p.update_running = update_running ? 1 : 0;
  return p;
}

struct PoolPush {  // shaders/pool_params.glsl
  uint32_t planes, H, W, OH, OW, K, S, PAD;
};
PoolPush pool_push(const PoolShape& s) {
  return PoolPush{u32(s.N * s.C), u32(s.H), u32(s.W), u32(s.OH()), u32(s.OW()), u32(s.K), u32(s.S), u32(s.P)};
}

void eltwise(vk::Recorder& rec, uint32_t mode, const Tensor& a, const Tensor& b, const Tensor& y, const char* label) {
  for (const Tensor* t : {&a, &b, &y})
    if (!t->defined() || t->dtype() != DType::f32 || t->numel() != y.numel())
      throw InputError(std::string(label) + ": " + t->describe() + " must be f32 with " + std::to_string(y.numel()) +
                       " elements like " + y.describe());
  struct Push {
    uint32_t n, mode;
  };
  rec.dispatch(rec.context().kernel("eltwise"), {a, b, y}, Push{u32(y.numel()), mode},
               vk::groups_1d(rec.context(), ceil_div(y.numel(), 1024)), label);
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

void check_norm(const NormShape& s) {
  if (s.N < 1 || s.C < 1 || s.H < 1 || s.W < 1 || !(s.eps > 0))
    throw InputError("norm: invalid shape N" + std::to_string(s.N) + " C" + std::to_string(s.C));
  if (s.kind == NormKind::Group && (s.groups < 1 || s.C % s.groups != 0))
    throw InputError("group norm: " + std::to_string(s.groups) + " groups do not divide " + std::to_string(s.C) +
                     " channels");
  if (s.C > 65535 || s.N > 65535 || s.units() > 65535)
    throw InputError("norm: more than 65535 channels, images or units");
  if (s.kind == NormKind::Batch && s.N * s.H * s.W < 2)
    throw InputError("batch norm needs more than one value per channel in training (N H W = 1); use group norm");
}

void norm_forward(vk::Recorder& rec, const NormShape& s, const NormTensors& t, const Tensor& running_mean,
                  const Tensor& running_var, const Tensor& y, const NormMode& mode) {
  const Tensor &x = t.x, &gamma = t.gamma, &beta = t.beta, &mean = t.mean, &invstd = t.invstd;
  const bool training = mode.training, relu = mode.relu, update_running = mode.update_running;
  check_norm(s);
  const char* op = s.kind == NormKind::Batch ? "batch norm" : "group norm";
  require(x, s.x_shape(), op, "x");
  require(y, s.x_shape(), op, "y");
  require(gamma, {s.C}, op, "weight");
  require(beta, {s.C}, op, "bias");
  require(mean, {s.units()}, op, "saved mean");
  require(invstd, {s.units()}, op, "saved invstd");
  const bool bn = s.kind == NormKind::Batch;
  if (bn) {
    require(running_mean, {s.C}, op, "running_mean");
    require(running_var, {s.C}, op, "running_var");
  }
  vk::Context& ctx = rec.context();
  const bool batch_stats = training || !bn;
  const NormPush p = norm_push(s, batch_stats, relu, bn && training && update_running);
  const Tensor& rm = bn ? running_mean : mean;
  const Tensor& rv = bn ? running_var : invstd;
  if (batch_stats)
    rec.dispatch(ctx.kernel("norm_stats"), {x, mean, invstd, rm, rv}, p, vk::Groups{u32(s.units()), 1, 1},
                 std::string(op) + "/stats");
  else
    rec.dispatch(ctx.kernel("norm_eval_stats"), {mean, invstd, rm, rv}, p, vk::Groups{u32(ceil_div(s.C, 64)), 1, 1},
                 std::string(op) + "/eval_stats");
  rec.dispatch(ctx.kernel("norm_apply"), {x, mean, invstd, gamma, beta, y}, p,
               vk::Groups{u32(ceil_div(s.H * s.W, 1024)), u32(s.C), u32(s.N)}, std::string(op) + "/apply");
}

void norm_update_running(vk::Recorder& rec, const NormShape& s, const Tensor& mean, const Tensor& invstd,
                         const Tensor& running_mean, const Tensor& running_var, const Tensor& gate) {
  if (s.kind != NormKind::Batch) throw Error("norm_update_running: only batch norm has running statistics");
  for (const Tensor* t : {&mean, &invstd, &running_mean, &running_var}) require(*t, {s.C}, "batch norm", "statistics");
  if (gate.dtype() != DType::u32 || gate.numel() < 12)
    throw InputError("batch norm: gate " + gate.describe() + " is not an optimizer state");
  struct Push {
    uint32_t C;
    float count, momentum, eps;
  };
  rec.dispatch(rec.context().kernel("norm_running_update"), {mean, invstd, running_mean, running_var, gate},
               Push{u32(s.C), float(s.N * s.H * s.W), s.momentum, s.eps}, vk::Groups{u32(ceil_div(s.C, 64)), 1, 1},
               "batch norm/running");
}

void norm_backward(vk::Recorder& rec, const NormShape& s, const NormTensors& t, const Tensor& dy, const Tensor& sums,
                   const Tensor& dx, const Tensor& dgamma, const Tensor& dbeta, const NormMode& mode) {
  const Tensor &x = t.x, &gamma = t.gamma, &beta = t.beta, &mean = t.mean, &invstd = t.invstd;
  const bool training = mode.training, relu = mode.relu;
  check_norm(s);
  const char* op = s.kind == NormKind::Batch ? "batch norm backward" : "group norm backward";
  require(x, s.x_shape(), op, "x");
  require(dy, s.x_shape(), op, "dy");
  require(dx, s.x_shape(), op, "dx");
  require(gamma, {s.C}, op, "weight");
  require(beta, {s.C}, op, "bias");
  require(dgamma, {s.C}, op, "weight gradient");
  require(dbeta, {s.C}, op, "bias gradient");
  require(mean, {s.units()}, op, "saved mean");
  require(invstd, {s.units()}, op, "saved invstd");
  require(sums, {2 * s.units()}, op, "sums scratch");
  vk::Context& ctx = rec.context();
  const NormPush p = norm_push(s, training || s.kind == NormKind::Group, relu, false);
  rec.dispatch(ctx.kernel("norm_bwd_sums"), {x, dy, mean, invstd, gamma, beta, sums, dgamma, dbeta}, p,
               vk::Groups{u32(std::max(s.units(), s.C)), 2, 1}, std::string(op) + "/sums");
  rec.dispatch(ctx.kernel("norm_bwd_apply"), {x, dy, mean, invstd, gamma, beta, sums, dx}, p,
               vk::Groups{u32(ceil_div(s.H * s.W, 1024)), u32(s.C), u32(s.N)}, std::string(op) + "/apply");
}

void relu(vk::Recorder& rec, const Tensor& x, const Tensor& y) { eltwise(rec, 0, x, x, y, "relu"); }
void add_relu(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y) {
  eltwise(rec, 1, a, b, y, "add_relu");
}
void add(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y) { eltwise(rec, 2, a, b, y, "add"); }
void relu_backward(vk::Recorder& rec, const Tensor& dy, const Tensor& y, const Tensor& dx) {
  eltwise(rec, 3, dy, y, dx, "relu_backward");
}
void accumulate(vk::Recorder& rec, const Tensor& x, const Tensor& y) { eltwise(rec, 4, x, x, y, "accumulate"); }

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

void linear_forward(vk::Recorder& rec, const Tensor& x, const Tensor& w, const Tensor& b, const Tensor& y) {
  if (x.rank() != 2 || w.rank() != 2)
    throw InputError("linear: x " + x.describe() + " and weight " + w.describe() + " must be matrices");
  const int64_t B = x.dim(0), in = x.dim(1), out = w.dim(0);
  require(w, {out, in}, "linear", "weight");
  require(y, {B, out}, "linear", "y");
  if (b.defined()) require(b, {out}, "linear", "bias");
  // y[b, o] = sum_i x[b, i] w[o, i]: A = x (rows b), B(k = i, n = o) = w[o, i].
  ops::gemm_strided(rec, ops::GemmStrides{B, out, in, in, 1, 1, in, out, 1}, x, w, y, b);
}

void linear_accumulate(vk::Recorder& rec, const Tensor& x, const Tensor& w, const Tensor& y) {
  if (x.rank() != 2 || w.rank() != 2)
    throw InputError("linear: x " + x.describe() + " and weight " + w.describe() + " must be matrices");
  const int64_t B = x.dim(0), in = x.dim(1), out = w.dim(0);
  require(w, {out, in}, "linear", "weight");
  require(y, {B, out}, "linear", "y");
  ops::gemm_strided(rec, ops::GemmStrides{B, out, in, in, 1, 1, in, out, 1}, x, w, y, {}, 1.0f, 1.0f);
}

void linear_backward(vk::Recorder& rec, const Tensor& x, const Tensor& w, const Tensor& dy, const Tensor& dx,
                     const Tensor& dw, const Tensor& db) {
  const int64_t B = x.dim(0), in = x.dim(1), out = w.dim(0);
  require(dy, {B, out}, "linear backward", "dy");
  require(dw, {out, in}, "linear backward", "weight gradient");
  if (dx.defined()) {  // dx[b, i] = sum_o dy[b, o] w[o, i]
    require(dx, {B, in}, "linear backward", "dx");
    ops::gemm_strided(rec, ops::GemmStrides{B, in, out, out, 1, in, 1, in, 1}, dy, w, dx);
  }
  // dw[o, i] = sum_b dy[b, o] x[b, i]: A(m = o, k = b) = dy[b, o].
  ops::gemm_strided(rec, ops::GemmStrides{out, in, B, 1, out, in, 1, in, 1}, dy, x, dw);
  if (db.defined()) {
    require(db, {out}, "linear backward", "bias gradient");
    ops::sum_rows(rec, dy, B, db, "linear/bias_grad");
  }
}

void mse_loss(vk::Recorder& rec, const Tensor& y, const Tensor& t, float lambda, const Tensor& g, const Tensor& loss) {
  require(t, y.shape(), "mse loss", "target");
  require(g, y.shape(), "mse loss", "gradient");
  require(loss, {1}, "mse loss", "loss");
  struct Push {
    uint32_t n;
    float lambda;
  };
  rec.dispatch(rec.context().kernel("mse_loss"), {y, t, g, loss}, Push{u32(y.numel()), lambda}, vk::Groups{1, 1, 1},
               "mse_loss");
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

namespace {
// Elements of unit u as flat indices, and the channel of each.
std::vector<std::pair<size_t, int64_t>> unit_elements(const NormShape& s, int64_t u) {
  std::vector<std::pair<size_t, int64_t>> e;
  const int64_t HW = s.H * s.W;
  if (s.kind == NormKind::Batch) {
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t p = 0; p < HW; ++p) e.emplace_back(size_t((n * s.C + u) * HW + p), u);
  } else {
    const int64_t n = u / s.groups, g = u % s.groups, cg = s.C / s.groups;
    for (int64_t c = g * cg; c < (g + 1) * cg; ++c)
      for (int64_t p = 0; p < HW; ++p) e.emplace_back(size_t((n * s.C + c) * HW + p), c);
  }
  return e;
}
}  // namespace

NormOut norm_forward(const NormShape& s, const Vec& x, const Vec& gamma, const Vec& beta, Vec running_mean,
                     Vec running_var, bool training, bool relu) {
  NormOut o;
  const bool batch_stats = training || s.kind == NormKind::Group;
  o.y.assign(x.size(), 0.0);
  o.mean.assign(size_t(s.units()), 0.0);
  o.invstd.assign(size_t(s.units()), 0.0);
  for (int64_t u = 0; u < s.units(); ++u) {
    const auto e = unit_elements(s, u);
    double m, var;
    if (batch_stats) {
      m = 0;
      for (auto [i, c] : e) m += x[i];
      m /= double(e.size());
      var = 0;
      for (auto [i, c] : e) var += (x[i] - m) * (x[i] - m);
      var /= double(e.size());
      if (s.kind == NormKind::Batch && training) {
        running_mean[u] = (1 - s.momentum) * running_mean[u] + s.momentum * m;
        running_var[u] = (1 - s.momentum) * running_var[u] + s.momentum * var * double(e.size()) / double(e.size() - 1);
      }
    } else {
      m = running_mean[u];
      var = running_var[u];
    }
    o.mean[u] = m;
    o.invstd[u] = 1.0 / std::sqrt(var + s.eps);
    for (auto [i, c] : e) {
      const double v = gamma[c] * (x[i] - m) * o.invstd[u] + beta[c];
      o.y[i] = relu ? std::max(v, 0.0) : v;
    }
  }
  o.running_mean = std::move(running_mean);
  o.running_var = std::move(running_var);
  return o;
}

void norm_backward(const NormShape& s, const Vec& x, const Vec& dy, const Vec& gamma, const Vec& beta, const Vec& mean,
                   const Vec& invstd, bool training, bool relu, Vec& dx, Vec& dgamma, Vec& dbeta) {
  const bool batch_stats = training || s.kind == NormKind::Group;
  dx.assign(x.size(), 0.0);
  dgamma.assign(size_t(s.C), 0.0);
  dbeta.assign(size_t(s.C), 0.0);
  for (int64_t u = 0; u < s.units(); ++u) {
    const auto e = unit_elements(s, u);
    double s1 = 0, s2 = 0;
    std::vector<double> g(e.size()), xh(e.size());
    for (size_t k = 0; k < e.size(); ++k) {
      const auto [i, c] = e[k];
      xh[k] = (x[i] - mean[u]) * invstd[u];
      g[k] = dy[i];
      if (relu && gamma[c] * xh[k] + beta[c] <= 0) g[k] = 0;
      dgamma[c] += g[k] * xh[k];
      dbeta[c] += g[k];
      s1 += g[k] * gamma[c];
      s2 += g[k] * gamma[c] * xh[k];
    }
    const double n = double(e.size());
    for (size_t k = 0; k < e.size(); ++k) {
      const auto [i, c] = e[k];
      dx[i] = batch_stats ? invstd[u] * (g[k] * gamma[c] - s1 / n - xh[k] * s2 / n) : invstd[u] * g[k] * gamma[c];
    }
  }
}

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

Vec linear_forward(int64_t B, int64_t in, int64_t out, const Vec& x, const Vec& w, const Vec& b) {
  Vec y(size_t(B * out));
  for (int64_t r = 0; r < B; ++r)
    for (int64_t o = 0; o < out; ++o) {
      double acc = b.empty() ? 0.0 : b[o];
      for (int64_t i = 0; i < in; ++i) acc += x[r * in + i] * w[o * in + i];
      y[r * out + o] = acc;
    }
  return y;
}

void linear_backward(int64_t B, int64_t in, int64_t out, const Vec& x, const Vec& w, const Vec& dy, Vec& dx, Vec& dw,
                     Vec& db) {
  dx.assign(size_t(B * in), 0.0);
  dw.assign(size_t(out * in), 0.0);
  db.assign(size_t(out), 0.0);
  for (int64_t r = 0; r < B; ++r)
    for (int64_t o = 0; o < out; ++o) {
      const double g = dy[r * out + o];
      db[o] += g;
      for (int64_t i = 0; i < in; ++i) {
        dx[r * in + i] += g * w[o * in + i];
        dw[o * in + i] += g * x[r * in + i];
      }
    }
}

}  // namespace ref

}  // namespace auface::nn
