// The network benchmarks: convolution forward / input gradient / weight gradient at ResNet-18's
// layer shapes, a whole ResNet training step, and the planned memory of a ResNet-50 step;
// with --torch, the same in PyTorch on the CPU (bench/torch_nn.py) side by side.
#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "harness.h"
#include "nn/layers.h"
#include "nn/resnet.h"
#include "nn/train_step.h"

namespace auface::bench {

namespace {

// ResNet-18's distinct convolutions for an input of size x size at batch n.
std::vector<nn::ConvShape> resnet18_convs(int64_t n, int64_t size) {
  std::vector<nn::ConvShape> v;
  const int64_t s1 = (size + 1) / 2, s2 = (s1 + 1) / 2;  // after conv1, after the max pool
  v.push_back({n, 3, size, size, 64, 7, 7, 2, 3});
  v.push_back({n, 64, s2, s2, 64, 3, 3, 1, 1});
  int64_t s = s2, c = 64;
  for (int64_t w : {128, 256, 512}) {
    const int64_t h = (s + 1) / 2;
    v.push_back({n, c, s, s, w, 3, 3, 2, 1});  // first conv of the stage
    v.push_back({n, w, h, h, w, 3, 3, 1, 1});  // the others
    v.push_back({n, c, s, s, w, 1, 1, 2, 0});  // downsample
    s = h, c = w;
  }
  return v;
}

// One element of each pass in double, for verification.
// Each returns the sum and (in mag) the sum of |terms|, which scales the float tolerance.
double conv_y(const nn::ConvShape& s, const std::vector<float>& x, const std::vector<float>& w, int64_t n, int64_t co,
              int64_t oh, int64_t ow, double& mag) {
  double a = 0;
  mag = 0;
  for (int64_t ci = 0; ci < s.Cin; ++ci)
    for (int64_t kh = 0; kh < s.KH; ++kh)
      for (int64_t kw = 0; kw < s.KW; ++kw) {
        const int64_t ih = oh * s.S - s.P + kh, iw = ow * s.S - s.P + kw;
        if (ih >= 0 && iw >= 0 && ih < s.H && iw < s.W) {
          const double t =
              double(w[((co * s.Cin + ci) * s.KH + kh) * s.KW + kw]) * x[((n * s.Cin + ci) * s.H + ih) * s.W + iw];
          a += t, mag += std::abs(t);
        }
      }
  return a;
}
double conv_dx(const nn::ConvShape& s, const std::vector<float>& dy, const std::vector<float>& w, int64_t n, int64_t ci,
               int64_t ih, int64_t iw, double& mag) {
  double a = 0;
  mag = 0;
  for (int64_t co = 0; co < s.Cout; ++co)
    for (int64_t kh = 0; kh < s.KH; ++kh)
      for (int64_t kw = 0; kw < s.KW; ++kw) {
        const int64_t th = ih + s.P - kh, tw = iw + s.P - kw;
        if (th < 0 || tw < 0 || th % s.S || tw % s.S || th / s.S >= s.OH() || tw / s.S >= s.OW()) continue;
        const double t = double(w[((co * s.Cin + ci) * s.KH + kh) * s.KW + kw]) *
                         dy[((n * s.Cout + co) * s.OH() + th / s.S) * s.OW() + tw / s.S];
        a += t, mag += std::abs(t);
      }
  return a;
}
double conv_dw(const nn::ConvShape& s, const std::vector<float>& dy, const std::vector<float>& x, int64_t co,
               int64_t ci, int64_t kh, int64_t kw, double& mag) {
  double a = 0;
  mag = 0;
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t oh = 0; oh < s.OH(); ++oh)
      for (int64_t ow = 0; ow < s.OW(); ++ow) {
        const int64_t ih = oh * s.S - s.P + kh, iw = ow * s.S - s.P + kw;
        if (ih >= 0 && iw >= 0 && ih < s.H && iw < s.W) {
          const double t =
              double(dy[((n * s.Cout + co) * s.OH() + oh) * s.OW() + ow]) * x[((n * s.Cin + ci) * s.H + ih) * s.W + iw];
          a += t, mag += std::abs(t);
        }
      }
  return a;
}

nlohmann::json shape_json(const nn::ConvShape& s) {
  return {{"N", s.N}, {"Cin", s.Cin}, {"HW", s.H}, {"Cout", s.Cout}, {"k", s.KH}, {"s", s.S}, {"p", s.P}};
}

std::vector<Result> conv_bench(vk::Context& ctx, const Config& cfg) {
  std::vector<Result> out;
  const auto ceiling = sgemm_bench(ctx, cfg);
  out.insert(out.end(), ceiling.begin(), ceiling.end());
  const double sgemm = ceiling[0].metric_value;
  std::vector<nn::ConvShape> shapes;
  for (int64_t size : cfg.quick ? std::vector<int64_t>{32} : std::vector<int64_t>{224, 64})
    for (const auto& s : resnet18_convs(cfg.quick ? 2 : 8, size)) shapes.push_back(s);
  nlohmann::json torch_shapes = nlohmann::json::array();
  std::vector<double> fwd_rates, all_rates;
  std::mt19937 rng(5);
  for (const auto& s : shapes) {
    const auto xv = normal_floats(size_t(shape_numel(s.x_shape())), 1, 1.0f),
               wv = normal_floats(size_t(shape_numel(s.w_shape())), 2, 0.1f),
               dyv = normal_floats(size_t(shape_numel(s.y_shape())), 3, 1.0f);
    Tensor x = Tensor::from<float>(ctx, xv, s.x_shape(), "x"), w = Tensor::from<float>(ctx, wv, s.w_shape(), "w"),
           dy = Tensor::from<float>(ctx, dyv, s.y_shape(), "dy");
    Tensor y = Tensor::empty(ctx, s.y_shape(), DType::f32, "y"), dx = Tensor::empty(ctx, s.x_shape(), DType::f32, "dx"),
           dw = Tensor::empty(ctx, s.w_shape(), DType::f32, "dw");
    Tensor scratch = nn::make_conv_wgrad_scratch(ctx, s);
    const char* names[3] = {"conv_fwd", "conv_dgrad", "conv_wgrad"};
    for (int pass = 0; pass < 3; ++pass) {
      // The stem's input gradient (the image's) is never computed by the network.
      if (pass == 1 && s.Cin == 3) continue;
      vk::Recorder rec(ctx, timed(names[pass]));
      rec.begin();
      if (pass == 0) nn::conv_forward(rec, s, x, w, y);
      if (pass == 1) nn::conv_backward_input(rec, s, dy, w, dx);
      if (pass == 2) nn::conv_backward_weight(rec, s, dy, x, dw, scratch);
      rec.end();
      rec.run();
      const auto got = (pass == 0 ? y : pass == 1 ? dx : dw).download<float>();
      for (int k = 0; k < 16; ++k) {
        double want, mag;
        size_t at;
        if (pass == 0) {
          const int64_t n = rng() % s.N, c = rng() % s.Cout, h = rng() % s.OH(), q = rng() % s.OW();
          want = conv_y(s, xv, wv, n, c, h, q, mag), at = size_t(((n * s.Cout + c) * s.OH() + h) * s.OW() + q);
        } else if (pass == 1) {
          const int64_t n = rng() % s.N, c = rng() % s.Cin, h = rng() % s.H, q = rng() % s.W;
          want = conv_dx(s, dyv, wv, n, c, h, q, mag), at = size_t(((n * s.Cin + c) * s.H + h) * s.W + q);
        } else {
          const int64_t co = rng() % s.Cout, ci = rng() % s.Cin, kh = rng() % s.KH, kw = rng() % s.KW;
          want = conv_dw(s, dyv, xv, co, ci, kh, kw, mag), at = size_t(((co * s.Cin + ci) * s.KH + kh) * s.KW + kw);
        }
        require(std::abs(got[at] - want) <= 3e-5 * mag + 1e-6,
                std::string(names[pass]) + " " + s.describe() + ": element " + std::to_string(at) + " wrong");
      }
      Result r =
          time_recording(rec, cfg, std::string(names[pass]) + " " + s.describe(), shape_json(s), "GFLOP/s", s.flops());
      char buf[96];
      std::snprintf(buf, sizeof buf, "16 sampled elements vs double (3e-5 of sum |terms|); %.0f%% of sgemm",
                    100 * r.metric_value / sgemm);
      r.check = buf;
      (pass == 0 ? fwd_rates : all_rates).push_back(r.metric_value);
      if (pass == 0) all_rates.push_back(r.metric_value);
      out.push_back(r);
    }
    torch_shapes.push_back({s.N, s.Cin, s.H, s.W, s.Cout, s.KH, s.S, s.P});
  }
  auto median = [](std::vector<double> v) { return stats_of(std::move(v)).median; };
  Result sum;
  sum.kernel = "conv vs sgemm (median fwd)";
  sum.sizes = {{"shapes", shapes.size()}};
  sum.metric = "% of sgemm";
  sum.metric_value = 100 * median(fwd_rates) / sgemm;
  sum.verified = true;
  sum.check = "median over shapes of conv_fwd GFLOP/s / sgemm GFLOP/s (all passes: " +
              std::to_string(int(std::lround(100 * median(all_rates) / sgemm))) + "%)";
  out.push_back(sum);
  if (torch_requested()) {
    const auto j = run_python_peer("torch_nn.py",
                                   "--convs '" + torch_shapes.dump() + "' --reps " + std::to_string(cfg.reps) +
                                       " --warmup " + std::to_string(std::max(cfg.warmup, 1)),
                                   "python3-torch");
    size_t at = ceiling.size();
    for (const auto& c : j["convs"]) {
      const char* keys[3] = {"fwd_ns", "dgrad_ns", "wgrad_ns"};
      for (int pass = 0; pass < 3; ++pass) {
        if (pass == 1 && c["shape"][1] == 3) continue;
        Result t;
        const Result& ours = out[at++];
        t.kernel = "torch/" + ours.kernel;
        t.sizes = {{"torch", j["config"]["torch"]}, {"threads", j["config"]["threads"]}};
        t.wall_ns = Stats{c[keys[pass]]["median"], c[keys[pass]]["min"], c[keys[pass]]["max"]};
        t.gpu_ns = t.wall_ns;
        t.metric = "GFLOP/s";
        t.metric_value = double(c["flops"]) / t.wall_ns.median;
        t.verified = true;
        char buf[96];
        std::snprintf(buf, sizeof buf, "PyTorch CPU (oneDNN); auface/torch = %.3f", ours.metric_value / t.metric_value);
        t.check = buf;
        out.push_back(t);
      }
    }
  }
  return out;
}

std::vector<Result> resnet_step_bench(vk::Context& ctx, const Config& cfg) {
  const std::string arch = !cfg.arch.empty() ? cfg.arch : cfg.quick ? "tiny" : "resnet18";
  const int64_t B = cfg.batches_or({2}, {8}).front(), size = cfg.quick ? 32 : 224, outputs = 257;
  nn::ResNet net(ctx, nn::resnet_config(arch, outputs), B, size, size);
  net.init(1);
  nn::AdamW opt(ctx, net.param_count(), net.decay_end(), nn::AdamWOptions{1e-4f});
  nn::RegressionStep step(ctx, net, opt, vk::Timing::Total);
  const auto img = normal_floats(size_t(net.input().numel()), 1, 1.0f),
             tg = normal_floats(size_t(B * outputs), 2, 1.0f);
  Tensor input = net.input(), targets = step.targets();
  input.upload(img);
  targets.upload(tg);
  const float first = step.run();  // zero head: the output is 0, the loss mean(t^2)
  double want = 0;
  for (float t : tg) want += double(t) * t / double(tg.size());
  require(std::abs(first - want) <= 1e-5 * want,
          "resnet step: first loss " + std::to_string(first) + " != mean(t^2) " + std::to_string(want));
  require(opt.status().last_ok, "resnet step: the optimizer skipped the step");
  Result r = time_recording(step.recorder(), cfg, arch + " training step",
                            {{"B", B}, {"size", size}, {"outputs", outputs}}, "ms", 0);
  r.metric_value = r.gpu_ns.median / 1e6;
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "first loss = mean(t^2) of the zero head; %.2f images/s, %.2f GFLOP/s (3x forward flops)",
                double(B) / (r.gpu_ns.median / 1e9), 3 * net.forward_flops() / r.gpu_ns.median);
  r.check = buf;
  std::vector<Result> out{r};
  {  // Where the time goes: one run with a timestamp after every op, summed by op kind.
    nn::RegressionStep profiled(ctx, net, opt, vk::Timing::PerOp);
    profiled.run();
    std::map<std::string, std::pair<double, int>> by_kind;
    for (const auto& t : profiled.recorder().timings()) {
      const bool norm = t.label.rfind("batch norm", 0) == 0 || t.label.rfind("group norm", 0) == 0;
      const std::string kind = norm ? t.label : t.label.substr(0, t.label.find(' '));
      by_kind[kind].first += t.gpu_ns;
      by_kind[kind].second += 1;
    }
    std::vector<std::pair<std::string, std::pair<double, int>>> rows(by_kind.begin(), by_kind.end());
    std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.second.first > b.second.first; });
    double total = 0;
    for (const auto& row : rows) total += row.second.first;
    for (const auto& [kind, v] : rows) {
      Result p;
      p.kernel = arch + " step/" + kind;
      p.sizes = {{"ops", v.second}};
      p.gpu_ns = p.wall_ns = Stats{v.first, v.first, v.first};
      p.metric = "% of step";
      p.metric_value = 100 * v.first / total;
      p.verified = true;
      p.check = "one run, timestamp after every op (drains lavapipe: the sum exceeds the plain step)";
      out.push_back(p);
    }
  }
  Result mem;
  mem.kernel = arch + " step memory (planned)";
  mem.sizes = r.sizes;
  mem.metric = "MiB";
  mem.metric_value = double(net.plan().total()) / (1 << 20);
  mem.verified = true;
  mem.check = net.plan().describe();
  out.push_back(mem);
  if (torch_requested() && !cfg.quick && (arch == "resnet18" || arch == "resnet50")) {
    const auto j = run_python_peer("torch_nn.py",
                                   "--step " + std::to_string(B) + "," + std::to_string(size) + " --arch " + arch +
                                       " --reps " + std::to_string(std::min(cfg.reps, 5)),
                                   "python3-torch");
    Result t;
    t.kernel = "torch/" + r.kernel;
    t.sizes = {{"torch", j["config"]["torch"]}, {"threads", j["config"]["threads"]}};
    t.wall_ns = Stats{j["step"]["wall_ns"]["median"], j["step"]["wall_ns"]["min"], j["step"]["wall_ns"]["max"]};
    t.gpu_ns = t.wall_ns;
    t.metric = "ms";
    t.metric_value = t.wall_ns.median / 1e6;
    t.verified = true;
    std::snprintf(buf, sizeof buf, "PyTorch CPU, same network and AdamW; auface time / torch time = %.2f",
                  r.gpu_ns.median / t.wall_ns.median);
    t.check = buf;
    out.push_back(t);
  }
  return out;
}

std::vector<Result> resnet50_memory_bench(vk::Context& ctx, const Config& cfg) {
  const int64_t B = 30, size = 224, outputs = 257;
  const nn::ResNet net(ctx, nn::resnet_config("resnet50", outputs), B, size, size, true);
  const auto& p = net.plan();
  auto mibs = [](double b) { return b / (1 << 20); };
  std::vector<Result> out;
  for (auto [what, bytes] :
       std::vector<std::pair<const char*, uint64_t>>{{"total", p.total()},
                                                     {"activation arena", p.arena},
                                                     {"kept for backward", p.activations_saved},
                                                     {"weights+grads+AdamW", p.weights + p.gradients + p.optimizer}}) {
    Result r;
    r.kernel = std::string("resnet50 step memory: ") + what;
    r.sizes = {{"B", B}, {"size", size}, {"outputs", outputs}};
    r.metric = "MiB";
    r.metric_value = mibs(double(bytes));
    r.verified = true;
    r.check = "planned before running (nn::ResNet plan-only); " + p.describe();
    out.push_back(r);
  }
  if (torch_requested() && !cfg.quick) {
    const auto j =
        run_python_peer("torch_nn.py", "--memory " + std::to_string(B) + "," + std::to_string(size), "python3-torch");
    const auto& m = j["memory"];
    const double fixed =
        double(m["params_bytes"]) + double(m["buffers_bytes"]) + double(m["grads_bytes"]) + double(m["adamw_bytes"]);
    Result t;
    t.kernel = "torch/resnet50 saved for backward";
    t.sizes = {{"torch", j["config"]["torch"]}, {"B", B}};
    t.metric = "MiB";
    t.metric_value = mibs(double(m["saved_bytes"]));
    t.verified = true;
    t.check = std::string(m["method"]) +
              "; + weights, grads, AdamW = " + std::to_string(int(mibs(fixed + double(m["saved_bytes"])))) +
              " MiB (before backward's own temporaries)";
    out.push_back(t);
  }
  return out;
}

}  // namespace

const std::vector<Benchmark>& nn_benchmarks() {
  static const std::vector<Benchmark> all = {
      {"conv", "convolution fwd / input grad / weight grad at ResNet-18 shapes (batch 8; 224 and 64 inputs) vs sgemm",
       conv_bench},
      {"resnet_step",
       "one ResNet-18 training step (batch 8, 224x224: forward, MSE, backward, AdamW); --arch, --batch pick others",
       resnet_step_bench},
      {"resnet50_memory", "planned device memory of a ResNet-50 training step at batch 30, 224x224",
       resnet50_memory_bench},
  };
  return all;
}

}  // namespace auface::bench
