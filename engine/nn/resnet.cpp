#include "nn/resnet.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <set>

#include "vk/context.h"

namespace auface::nn {

namespace {

std::string mib(uint64_t b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / (1 << 20));
  return buf;
}

struct Interval {
  uint64_t bytes;
  int first, last;
  uint64_t offset = 0;
};

// First-fit offsets, largest tensors first: each goes at the lowest offset where it overlaps
// no placed tensor whose lifetime intersects its own. Returns the peak.
uint64_t place(std::vector<Interval>& v) {
  std::vector<size_t> order(v.size());
  for (size_t i = 0; i < v.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v[a].bytes > v[b].bytes; });
  std::vector<size_t> placed;
  uint64_t peak = 0;
  for (size_t i : order) {
    std::vector<std::pair<uint64_t, uint64_t>> busy;
    for (size_t j : placed)
      if (v[j].first <= v[i].last && v[i].first <= v[j].last) busy.emplace_back(v[j].offset, v[j].offset + v[j].bytes);
    std::sort(busy.begin(), busy.end());
    uint64_t at = 0;
    for (const auto& [b, e] : busy) {
      if (at + v[i].bytes <= b) break;
      at = std::max(at, e);
    }
    v[i].offset = at;
    peak = std::max(peak, at + v[i].bytes);
    placed.push_back(i);
  }
  return peak;
}

}  // namespace

ResNetConfig resnet_config(const std::string& arch, int64_t outputs, NormKind norm) {
  ResNetConfig c;
  c.arch = arch;
  c.outputs = outputs;
  c.norm = norm;
  c.widths = {64, 128, 256, 512};
  if (arch == "resnet18")
    c.blocks = {2, 2, 2, 2};
  else if (arch == "resnet34")
    c.blocks = {3, 4, 6, 3};
  else if (arch == "resnet50")
    c.blocks = {3, 4, 6, 3}, c.bottleneck = true;
  else if (arch == "resnet101")
    c.blocks = {3, 4, 23, 3}, c.bottleneck = true;
  else if (arch == "tiny")
    c.blocks = {1, 1, 1, 1}, c.widths = {8, 16, 16, 32}, c.stem = 8, c.groups = 4;
  else
    throw InputError("unknown network '" + arch + "': use resnet18, resnet34, resnet50, resnet101 or tiny");
  if (outputs < 1) throw InputError("network outputs must be positive");
  return c;
}

std::string MemoryPlan::describe() const {
  return "total " + mib(total()) + " = weights " + mib(weights) + " + gradients " + mib(gradients) + " + AdamW " +
         mib(optimizer) + " + activation arena " + mib(arena) + " (" + std::to_string(tensors) + " tensors, " +
         mib(arena_unshared) + " unshared; kept for backward " + mib(activations_saved) + ")";
}

ResNet::ResNet(vk::Context& ctx, ResNetConfig cfg, int64_t batch, int64_t height, int64_t width, bool plan_only)
    : ctx_(ctx), cfg_(std::move(cfg)), B_(batch), H_(height), W_(width) {
  if (B_ < 1 || H_ < 1 || W_ < 1) throw InputError("resnet: batch and image size must be positive");
  if (cfg_.blocks.size() != cfg_.widths.size() || cfg_.blocks.empty())
    throw InputError("resnet: blocks and widths need one entry per stage");
  build();
  plan_memory(plan_only);
}

int ResNet::slot(Shape s, std::string name, DType d) {
  Slot sl;
  sl.shape = std::move(s);
  sl.name = std::move(name);
  sl.dtype = d;
  slots_.push_back(std::move(sl));
  return int(slots_.size()) - 1;
}

int ResNet::add_param(const std::string& name, Shape s, bool decay) {
  params_.push_back(ParamInfo{name, std::move(s), -1, decay});
  return int(params_.size()) - 1;
}

int ResNet::conv(const std::string& name, int x, int64_t cout, int64_t k, int64_t stride, int64_t pad) {
  const Shape xs = slots_[x].shape;  // a copy: slot() may reallocate slots_
  Node n{};
  n.op = Op::Conv;
  n.name = name;
  n.conv = ConvShape{xs[0], xs[1], xs[2], xs[3], cout, k, k, stride, pad};
  check_conv(n.conv);
  n.in = x;
  n.weight = add_param(name + ".weight", n.conv.w_shape(), true);
  n.out = slot(n.conv.y_shape(), name);
  nodes_.push_back(n);
  return n.out;
}

int ResNet::norm(const std::string& name, int x, bool relu) {
  const Shape xs = slots_[x].shape;  // a copy: slot() may reallocate slots_
  Node n{};
  n.op = Op::Norm;
  n.name = name;
  n.norm = NormShape{xs[0], xs[1], xs[2], xs[3], cfg_.norm, 1};
  if (cfg_.norm == NormKind::Group) {
    int64_t g = std::min(cfg_.groups, xs[1]);
    while (xs[1] % g) --g;
    n.norm.groups = g;
  }
  check_norm(n.norm);
  n.relu = relu;
  n.in = x;
  n.weight = add_param(name + ".weight", {xs[1]}, false);
  n.bias = add_param(name + ".bias", {xs[1]}, false);
  if (cfg_.norm == NormKind::Batch) {
    buffers_.push_back(ParamInfo{name + ".running_mean", {xs[1]}, -1, false});
    n.running_mean = int(buffers_.size()) - 1;
    buffers_.push_back(ParamInfo{name + ".running_var", {xs[1]}, -1, false});
    n.running_var = int(buffers_.size()) - 1;
  }
  n.saved = slot({n.norm.units()}, name + " mean");
  n.saved2 = slot({n.norm.units()}, name + " invstd");
  n.scratch = slot({2 * n.norm.units()}, name + " sums");
  n.out = slot(xs, name);
  nodes_.push_back(n);
  return n.out;
}

void ResNet::build() {
  input_ = slot({B_, cfg_.in_channels, H_, W_}, "input");
  int x = conv("conv1", input_, cfg_.stem, 7, 2, 3);
  x = norm("bn1", x, true);
  {
    const Shape s = slots_[x].shape;
    Node n{};
    n.op = Op::MaxPool;
    n.name = "maxpool";
    n.pool = PoolShape{s[0], s[1], s[2], s[3], 3, 2, 1};
    n.in = x;
    n.out = slot(n.pool.y_shape(), "maxpool");
    n.saved = slot(n.pool.y_shape(), "maxpool arg", DType::i32);
    nodes_.push_back(n);
    x = n.out;
  }
  int64_t channels = cfg_.stem;
  for (size_t st = 0; st < cfg_.blocks.size(); ++st)
    for (int64_t b = 0; b < cfg_.blocks[st]; ++b) {
      const std::string p = "layer" + std::to_string(st + 1) + "." + std::to_string(b) + ".";
      const int64_t stride = (st > 0 && b == 0) ? 2 : 1, w = cfg_.widths[st];
      const int64_t out_ch = cfg_.bottleneck ? 4 * w : w;
      int y;
      if (cfg_.bottleneck) {  // torchvision v1.5: the stride sits on the 3x3
        y = norm(p + "bn1", conv(p + "conv1", x, w, 1, 1, 0), true);
        y = norm(p + "bn2", conv(p + "conv2", y, w, 3, stride, 1), true);
        y = norm(p + "bn3", conv(p + "conv3", y, out_ch, 1, 1, 0), false);
      } else {
        y = norm(p + "bn1", conv(p + "conv1", x, w, 3, stride, 1), true);
        y = norm(p + "bn2", conv(p + "conv2", y, w, 3, 1, 1), false);
      }
      int skip = x;
      if (stride != 1 || channels != out_ch)
        skip = norm(p + "downsample.1", conv(p + "downsample.0", x, out_ch, 1, stride, 0), false);
      Node n{};
      n.op = Op::AddRelu;
      n.name = p + "add_relu";
      n.in = y;
      n.in2 = skip;
      n.out = slot(slots_[y].shape, p + "out");
      nodes_.push_back(n);
      x = n.out;
      channels = out_ch;
    }
  {
    Node n{};
    n.op = Op::AvgPool;
    n.name = "avgpool";
    n.in = x;
    n.out = slot({B_, channels}, "avgpool");
    nodes_.push_back(n);
    x = n.out;
  }
  Node fc{};
  fc.op = Op::Linear;
  fc.name = "fc";
  fc.in = x;
  fc.weight = add_param("fc.weight", {cfg_.outputs, channels}, true);
  fc.bias = add_param("fc.bias", {cfg_.outputs}, false);
  if (cfg_.extra_inputs > 0) {
    extra_ = slot({B_, cfg_.extra_inputs}, "extra input");
    fc.in2 = extra_;
    fc.weight2 = add_param("fc_extra.weight", {cfg_.outputs, cfg_.extra_inputs}, true);
  }
  fc.out = slot({B_, cfg_.outputs}, "fc");
  nodes_.push_back(fc);
  output_ = fc.out;
}

void ResNet::use(int s, int at) {
  if (s < 0) return;
  slots_[s].first = std::min(slots_[s].first, at);
  slots_[s].last = std::max(slots_[s].last, at);
}

void ResNet::plan_memory(bool plan_only) {
  plan_gradients();
  plan_lifetimes();
  const uint64_t align_bytes = layout_parameters();
  const std::vector<uint64_t> offsets = place_activations(align_bytes);
  if (!plan_only) allocate(offsets);
}

// Gradient slots: one per activation that needs one (not the input). The first writer in
// backward order (the last consumer in forward order) overwrites; later ones go through a
// temporary and accumulate. Convolutions get their weight-gradient split scratch.
void ResNet::plan_gradients() {
  const int L = int(nodes_.size());
  std::vector<int> grad_of(slots_.size(), -1);
  for (int i = L - 1; i >= 0; --i) {
    Node& n = nodes_[i];
    for (int k = 0; k < 2; ++k) {
      const int a = k == 0 ? n.in : n.in2;
      if (a < 0 || a == input_ || a == extra_) continue;
      int& g = k == 0 ? n.gin : n.gin2;
      if (grad_of[a] < 0) {
        grad_of[a] = slot(slots_[a].shape, "d " + slots_[a].name);
        g = grad_of[a];
      } else {
        g = grad_of[a];
        (k == 0 ? n.tmp : n.tmp2) = slot(slots_[a].shape, "d " + slots_[a].name + " (part)");
      }
    }
  }
  output_grad_ = slot(slots_[output_].shape, "d output");
  for (int i = 0; i < L; ++i) {
    Node& n = nodes_[i];
    if (n.out >= 0 && n.out != output_) n.gout = grad_of[n.out];
    if (n.out == output_) n.gout = output_grad_;
    if (n.op == Op::Conv) {
      const int64_t e = conv_wgrad_scratch_elements(n.conv);
      if (e > 0) n.scratch = slot({e}, n.name + " wgrad splits");
    }
  }
}

// Lifetimes over the schedule: forward node i at i, backward node i at 2L - 1 - i; what the
// backward reads of the forward is marked saved.
void ResNet::plan_lifetimes() {
  const int L = int(nodes_.size()), end = 2 * L;
  auto bwd = [&](int i) { return 2 * L - 1 - i; };
  use(input_, 0), use(input_, end);
  use(extra_, 0), use(extra_, end);
  use(output_, 0), use(output_, end);
  use(output_grad_, 0), use(output_grad_, end);
  for (int i = 0; i < L; ++i) {
    const Node& n = nodes_[i];
    const int f = i, b = bwd(i);
    use(n.in, f), use(n.in2, f), use(n.out, f);
    switch (n.op) {  // what backward reads of the forward
      case Op::Conv:
      case Op::Norm:
      case Op::Linear:
        use(n.in, b);
        slots_[n.in].saved = true;
        break;
      case Op::AddRelu:
        use(n.out, b);
        slots_[n.out].saved = true;
        break;
      default: break;
    }
    if (n.saved >= 0) use(n.saved, f), use(n.saved, b), slots_[n.saved].saved = true;
    if (n.running_mean >= 0) use(n.saved, end), use(n.saved2, end);  // read by record_update_running_stats
    if (n.saved2 >= 0) use(n.saved2, f), use(n.saved2, b), slots_[n.saved2].saved = true;
    if (n.scratch >= 0) use(n.scratch, b);
    use(n.gout, b);
    use(n.gin, b), use(n.gin2, b), use(n.tmp, b), use(n.tmp2, b);
  }
}

// Parameters: decayed weights first (AdamW decays [0, decay_end)), each aligned for binding;
// then the running statistics. Returns the binding alignment in bytes.
uint64_t ResNet::layout_parameters() {
  const uint64_t align_bytes = std::max<uint64_t>(256, ctx_.caps().min_storage_buffer_offset_alignment);
  const int64_t align = int64_t(align_bytes / 4);
  auto round = [&](int64_t n) { return (n + align - 1) / align * align; };
  for (int pass = 0; pass < 2; ++pass)
    for (auto& p : params_)
      if (p.decay == (pass == 0)) {
        p.offset = n_params_;
        n_params_ += round(shape_numel(p.shape));
      }
  decay_end_ = 0;
  for (const auto& p : params_)
    if (p.decay) decay_end_ = std::max(decay_end_, p.offset + shape_numel(p.shape));
  for (auto& b : buffers_) {
    b.offset = n_buffers_;
    n_buffers_ += round(shape_numel(b.shape));
  }
  return align_bytes;
}

// Activation slots placed in one arena by their lifetimes; returns each slot's byte offset.
std::vector<uint64_t> ResNet::place_activations(uint64_t align_bytes) {
  std::vector<Interval> iv;
  for (const auto& s : slots_) {
    const uint64_t bytes =
        (uint64_t(shape_numel(s.shape)) * dtype_size(s.dtype) + align_bytes - 1) / align_bytes * align_bytes;
    iv.push_back(Interval{bytes, s.first, s.last});
    plan_.arena_unshared += bytes;
    if (s.saved) plan_.activations_saved += bytes;
  }
  plan_.arena = place(iv);
  plan_.tensors = int64_t(slots_.size());
  plan_.weights = uint64_t(n_params_ + n_buffers_) * 4;
  plan_.gradients = uint64_t(n_params_) * 4;
  plan_.optimizer = 2 * uint64_t(n_params_) * 4;
  std::vector<uint64_t> offsets;
  for (const auto& v : iv) offsets.push_back(v.offset);
  return offsets;
}

// The device buffers: the activation arena, weights, gradients, running statistics.
void ResNet::allocate(const std::vector<uint64_t>& offsets) {
  const uint64_t range = ctx_.caps().max_storage_buffer_range;
  for (const auto& s : slots_) {
    const uint64_t bytes = uint64_t(shape_numel(s.shape)) * dtype_size(s.dtype);
    if (range && bytes > range)
      throw InputError("resnet: tensor '" + s.name + "' " + shape_str(s.shape) + " needs " + mib(bytes) +
                       ", more than the device binds at once (maxStorageBufferRange " + mib(range) +
                       "): lower the batch size or the image size");
  }
  std::shared_ptr<vk::Buffer> arena;
  try {
    arena = vk::Buffer::create(ctx_, plan_.arena, vk::MemoryKind::Device, cfg_.arch + " activations");
    weights_ = Tensor::empty(ctx_, {n_params_}, DType::f32, cfg_.arch + " weights");
    grads_ = Tensor::empty(ctx_, {n_params_}, DType::f32, cfg_.arch + " gradients");
    buffer_store_ = Tensor::empty(ctx_, {std::max<int64_t>(n_buffers_, 1)}, DType::f32, cfg_.arch + " running stats");
  } catch (const InputError&) { throw; } catch (const Error& e) {
    throw InputError("resnet: a training step of " + cfg_.arch + " at batch " + std::to_string(B_) + ", " +
                     std::to_string(H_) + "x" + std::to_string(W_) + " needs " + plan_.describe() +
                     "; the device could not provide it (" + e.what() + "): lower the batch size or the image size");
  }
  vk::BufferView whole{arena, 0, plan_.arena};
  for (size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    s.t = Tensor::wrap(whole.sub(offsets[i], uint64_t(shape_numel(s.shape)) * dtype_size(s.dtype)), s.shape, s.dtype,
                       s.name);
  }
  std::vector<uint32_t> ok(12, 0u);
  ok[2] = 1;  // OptimState.ok
  always_ok_ = Tensor::from<uint32_t>(ctx_, ok, {12}, "always ok");
  grads_.fill(0.0f);  // alignment padding stays zero forever
  weights_.fill(0.0f);
  buffer_store_.fill(0.0f);
  init(0);
}

const Tensor& ResNet::input() const { return slots_[input_].t; }
const Tensor& ResNet::extra_input() const {
  if (extra_ < 0) throw Error("resnet: this network has no extra input");
  return slots_[extra_].t;
}
const Tensor& ResNet::output() const { return slots_[output_].t; }
const Tensor& ResNet::output_grad() const { return slots_[output_grad_].t; }

int ResNet::param_index(const std::string& name) const {
  for (size_t i = 0; i < params_.size(); ++i)
    if (params_[i].name == name) return int(i);
  throw InputError("resnet: no parameter named '" + name + "'");
}

Tensor ResNet::weight_view(int i) const { return weights_.view(params_[i].offset, params_[i].shape, params_[i].name); }
Tensor ResNet::grad_view(int i) const {
  return grads_.view(params_[i].offset, params_[i].shape, "d " + params_[i].name);
}
Tensor ResNet::buffer_view(int i) const {
  return buffer_store_.view(buffers_[i].offset, buffers_[i].shape, buffers_[i].name);
}
Tensor ResNet::param(const std::string& name) const { return weight_view(param_index(name)); }
Tensor ResNet::grad(const std::string& name) const { return grad_view(param_index(name)); }

double ResNet::forward_flops() const {
  double f = 0;
  for (const auto& n : nodes_) {
    if (n.op == Op::Conv) f += n.conv.flops();
    if (n.op == Op::Linear) f += 2.0 * double(shape_numel(params_[n.weight].shape)) * double(B_);
    if (n.weight2 >= 0) f += 2.0 * double(shape_numel(params_[n.weight2].shape)) * double(B_);
  }
  return f;
}

void ResNet::init(uint64_t seed) {
  if (!weights_.defined()) throw Error("resnet: init on a plan-only network");
  std::vector<float> w(size_t(n_params_), 0.0f), buf(size_t(std::max<int64_t>(n_buffers_, 1)), 0.0f);
  std::mt19937_64 rng(seed);
  for (const auto& p : params_) {
    const int64_t n = shape_numel(p.shape);
    float* dst = w.data() + p.offset;
    if (p.shape.size() == 4) {  // kaiming_normal_(mode="fan_out", nonlinearity="relu")
      std::normal_distribution<double> g(0.0, std::sqrt(2.0 / double(p.shape[0] * p.shape[2] * p.shape[3])));
      for (int64_t i = 0; i < n; ++i) dst[i] = float(g(rng));
    } else if (p.name.size() > 7 && p.name.compare(p.name.size() - 7, 7, ".weight") == 0 && p.shape.size() == 1) {
      std::fill(dst, dst + n, 1.0f);  // norm weight
    }                                 // norm biases and the final linear layer stay zero
  }
  for (const auto& b : buffers_)
    if (b.name.find("running_var") != std::string::npos)
      std::fill(buf.data() + b.offset, buf.data() + b.offset + shape_numel(b.shape), 1.0f);
  weights_.upload(w);
  buffer_store_.upload(buf);
  batches_tracked = 0;
}

Tensor ResNet::target(const Node& n, int which) const {
  const int tmp = which == 0 ? n.tmp : n.tmp2, g = which == 0 ? n.gin : n.gin2;
  return slots_[tmp >= 0 ? tmp : g].t;
}

void ResNet::record_forward(vk::Recorder& rec, bool training) const {
  if (!weights_.defined()) throw Error("resnet: cannot run a plan-only network");
  for (const Node& n : nodes_) switch (n.op) {
      case Op::Conv: conv_forward(rec, n.conv, act(n.in), weight_view(n.weight), act(n.out)); break;
      case Op::Norm: {
        const Tensor rm = n.running_mean >= 0 ? buffer_view(n.running_mean) : act(n.saved);
        const Tensor rv = n.running_var >= 0 ? buffer_view(n.running_var) : act(n.saved2);
        norm_forward(rec, n.norm, {act(n.in), weight_view(n.weight), weight_view(n.bias), act(n.saved), act(n.saved2)},
                     rm, rv, act(n.out), {training, n.relu, false});
        break;
      }
      case Op::MaxPool: maxpool_forward(rec, n.pool, act(n.in), act(n.out), act(n.saved)); break;
      case Op::AddRelu: add_relu(rec, act(n.in), act(n.in2), act(n.out)); break;
      case Op::AvgPool: avgpool_forward(rec, act(n.in), act(n.out)); break;
      case Op::Linear:
        linear_forward(rec, act(n.in), weight_view(n.weight), weight_view(n.bias), act(n.out));
        if (n.in2 >= 0) linear_accumulate(rec, act(n.in2), weight_view(n.weight2), act(n.out));
        break;
    }
}

void ResNet::record_update_running_stats(vk::Recorder& rec, const Tensor& gate) const {
  for (const Node& n : nodes_)
    if (n.op == Op::Norm && n.running_mean >= 0)
      norm_update_running(rec, n.norm, act(n.saved), act(n.saved2), buffer_view(n.running_mean),
                          buffer_view(n.running_var), gate.defined() ? gate : always_ok_);
}

void ResNet::record_backward(vk::Recorder& rec) const {
  if (!weights_.defined()) throw Error("resnet: cannot run a plan-only network");
  for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {
    const Node& n = *it;
    const bool want_in = n.gin >= 0, want_in2 = n.gin2 >= 0;
    switch (n.op) {
      case Op::Conv:
        conv_backward_weight(rec, n.conv, act(n.gout), act(n.in), grad_view(n.weight),
                             n.scratch >= 0 ? act(n.scratch) : Tensor());
        if (want_in) conv_backward_input(rec, n.conv, act(n.gout), weight_view(n.weight), target(n, 0));
        break;
      case Op::Norm:
        norm_backward(rec, n.norm, {act(n.in), weight_view(n.weight), weight_view(n.bias), act(n.saved), act(n.saved2)},
                      act(n.gout), act(n.scratch), target(n, 0), grad_view(n.weight), grad_view(n.bias),
                      {true, n.relu});
        break;
      case Op::MaxPool: maxpool_backward(rec, n.pool, act(n.gout), act(n.saved), target(n, 0)); break;
      case Op::AddRelu:
        relu_backward(rec, act(n.gout), act(n.out), target(n, 0));
        if (want_in2) relu_backward(rec, act(n.gout), act(n.out), target(n, 1));
        break;
      case Op::AvgPool: avgpool_backward(rec, act(n.gout), target(n, 0)); break;
      case Op::Linear:
        linear_backward(rec, act(n.in), weight_view(n.weight), act(n.gout), target(n, 0), grad_view(n.weight),
                        grad_view(n.bias));
        if (n.in2 >= 0)
          linear_backward(rec, act(n.in2), weight_view(n.weight2), act(n.gout), {}, grad_view(n.weight2), {});
        break;
    }
    if (n.tmp >= 0) accumulate(rec, act(n.tmp), act(n.gin));
    if (n.tmp2 >= 0) accumulate(rec, act(n.tmp2), act(n.gin2));
  }
}

ResNet::Reference ResNet::reference_step(const std::vector<double>& input, const std::vector<double>& targets,
                                         const std::vector<double>& extra) const {
  using V = std::vector<double>;
  const auto wf = weights_.download<float>();
  auto P = [&](int i) {
    return V(wf.begin() + params_[i].offset, wf.begin() + params_[i].offset + shape_numel(params_[i].shape));
  };
  std::vector<V> value(slots_.size()), grad(slots_.size());
  std::vector<std::vector<int32_t>> args(slots_.size());
  value[input_] = input;
  if (extra_ >= 0) {
    if (int64_t(extra.size()) != B_ * cfg_.extra_inputs) throw InputError("resnet reference: the extra input's size");
    value[extra_] = extra;
  }
  for (const Node& n : nodes_) switch (n.op) {
      case Op::Conv: value[n.out] = ref::conv_forward(n.conv, value[n.in], P(n.weight)); break;
      case Op::Norm: {
        const V one(size_t(n.norm.C), 1.0);
        auto o = ref::norm_forward(n.norm, value[n.in], P(n.weight), P(n.bias), one, one, true, n.relu);
        value[n.out] = o.y;
        value[n.saved] = o.mean;
        value[n.saved2] = o.invstd;
        break;
      }
      case Op::MaxPool: value[n.out] = ref::maxpool_forward(n.pool, value[n.in], args[n.out]); break;
      case Op::AddRelu: {
        value[n.out].resize(value[n.in].size());
        for (size_t i = 0; i < value[n.in].size(); ++i)
          value[n.out][i] = std::max(value[n.in][i] + value[n.in2][i], 0.0);
        break;
      }
      case Op::AvgPool: {
        const Shape& s = slots_[n.in].shape;
        value[n.out] = ref::avgpool_forward(s[0] * s[1], s[2] * s[3], value[n.in]);
        break;
      }
      case Op::Linear: {
        const Shape& w = params_[n.weight].shape;
        value[n.out] = ref::linear_forward(B_, w[1], w[0], value[n.in], P(n.weight), P(n.bias));
        if (n.in2 >= 0) {
          const Shape& w2 = params_[n.weight2].shape;
          const V e = ref::linear_forward(B_, w2[1], w2[0], value[n.in2], P(n.weight2), V(size_t(w2[0]), 0.0));
          for (size_t i = 0; i < e.size(); ++i) value[n.out][i] += e[i];
        }
        break;
      }
    }
  Reference r;
  r.output = value[output_];
  const double count = double(r.output.size());
  V dout(r.output.size());
  for (size_t i = 0; i < dout.size(); ++i) {
    const double d = r.output[i] - targets[i];
    r.loss += d * d / count;
    dout[i] = 2 * d / count;
  }
  r.grads.assign(size_t(n_params_), 0.0);
  auto put = [&](int p, const V& g) { std::copy(g.begin(), g.end(), r.grads.begin() + params_[p].offset); };
  auto add_to = [&](int slot, const V& g) {
    if (slot < 0 || slot == input_) return;
    if (grad[slot].empty()) grad[slot].assign(g.size(), 0.0);
    for (size_t i = 0; i < g.size(); ++i) grad[slot][i] += g[i];
  };
  grad[output_] = dout;
  for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {
    const Node& n = *it;
    const V& gy = grad[n.out];
    switch (n.op) {
      case Op::Conv: {
        V dx, dw;
        ref::conv_backward(n.conv, value[n.in], P(n.weight), gy, dx, dw);
        put(n.weight, dw);
        add_to(n.in, dx);
        break;
      }
      case Op::Norm: {
        V dx, dg, db;
        ref::norm_backward(n.norm, value[n.in], gy, P(n.weight), P(n.bias), value[n.saved], value[n.saved2], true,
                           n.relu, dx, dg, db);
        put(n.weight, dg);
        put(n.bias, db);
        add_to(n.in, dx);
        break;
      }
      case Op::MaxPool: add_to(n.in, ref::maxpool_backward(n.pool, gy, args[n.out])); break;
      case Op::AddRelu: {
        V g(gy.size());
        for (size_t i = 0; i < g.size(); ++i) g[i] = value[n.out][i] > 0 ? gy[i] : 0.0;
        add_to(n.in, g);
        add_to(n.in2, g);
        break;
      }
      case Op::AvgPool: {
        const Shape& s = slots_[n.in].shape;
        V g(size_t(shape_numel(s)));
        const int64_t hw = s[2] * s[3];
        for (size_t i = 0; i < g.size(); ++i) g[i] = gy[i / size_t(hw)] / double(hw);
        add_to(n.in, g);
        break;
      }
      case Op::Linear: {
        const Shape& w = params_[n.weight].shape;
        V dx, dw, db;
        ref::linear_backward(B_, w[1], w[0], value[n.in], P(n.weight), gy, dx, dw, db);
        put(n.weight, dw);
        put(n.bias, db);
        add_to(n.in, dx);
        if (n.in2 >= 0) {
          const Shape& w2 = params_[n.weight2].shape;
          ref::linear_backward(B_, w2[1], w2[0], value[n.in2], P(n.weight2), gy, dx, dw, db);
          put(n.weight2, dw);
        }
        break;
      }
    }
  }
  return r;
}

io::SafeTensors ResNet::state_dict() const {
  io::SafeTensors st;
  const auto w = weights_.download<float>(), b = buffer_store_.download<float>();
  for (const auto& p : params_)
    st.tensors[p.name] =
        io::st_f32(std::vector<float>(w.begin() + p.offset, w.begin() + p.offset + shape_numel(p.shape)), p.shape);
  std::set<std::string> norms;
  for (const auto& q : buffers_) {
    st.tensors[q.name] =
        io::st_f32(std::vector<float>(b.begin() + q.offset, b.begin() + q.offset + shape_numel(q.shape)), q.shape);
    norms.insert(q.name.substr(0, q.name.rfind('.')));
  }
  for (const auto& n : norms) st.tensors[n + ".num_batches_tracked"] = io::st_i64(batches_tracked);
  st.metadata["arch"] = cfg_.arch;
  st.metadata["outputs"] = std::to_string(cfg_.outputs);
  st.metadata["norm"] = cfg_.norm == NormKind::Batch ? "batch" : "group";
  return st;
}

void ResNet::load_state_dict(const io::SafeTensors& st, const std::vector<std::string>& skip) {
  auto skipped = [&](const std::string& n) { return std::find(skip.begin(), skip.end(), n) != skip.end(); };
  std::set<std::string> known;
  auto w = weights_.download<float>(), b = buffer_store_.download<float>();
  for (const auto& p : params_) {
    known.insert(p.name);
    if (skipped(p.name)) continue;
    const auto v = st.f32(p.name, p.shape);
    std::copy(v.begin(), v.end(), w.begin() + p.offset);
  }
  int64_t tracked = -1;
  for (const auto& q : buffers_) {
    known.insert(q.name);
    const std::string norm = q.name.substr(0, q.name.rfind('.'));
    known.insert(norm + ".num_batches_tracked");
    if (skipped(q.name)) continue;
    const auto v = st.f32(q.name, q.shape);
    std::copy(v.begin(), v.end(), b.begin() + q.offset);
    auto it = st.tensors.find(norm + ".num_batches_tracked");
    if (it != st.tensors.end() && it->second.dtype == "I64" && it->second.data.size() == 8 && tracked < 0)
      std::memcpy(&tracked, it->second.data.data(), 8);
  }
  for (const auto& [name, t] : st.tensors)
    if (!known.count(name) && name.rfind("optim.", 0) != 0)
      throw InputError(st.source + ": tensor '" + name + "' is not part of " + cfg_.arch +
                       " (a checkpoint of another architecture?)");
  weights_.upload(w);
  buffer_store_.upload(b);
  if (tracked >= 0) batches_tracked = tracked;
}

}  // namespace auface::nn
