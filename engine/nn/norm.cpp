#include "nn/norm.h"

#include <cmath>
#include "nn/layer_util.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

namespace {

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

}  // namespace

const char* norm_name(NormKind k) { return k == NormKind::Group ? "group" : "batch"; }

NormKind norm_kind(const std::string& name) {
  if (name == "batch") return NormKind::Batch;
  if (name == "group") return NormKind::Group;
  throw InputError("'" + name + "' is not a normalisation (batch or group)");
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

namespace ref {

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

}  // namespace ref

}  // namespace auface::nn
