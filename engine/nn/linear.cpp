#include "nn/linear.h"

#include "nn/layer_util.h"
#include "ops/gemm.h"
#include "ops/reduce.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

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
