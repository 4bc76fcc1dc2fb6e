#pragma once
// ResNet encoders (He et al.; torchvision's layout and parameter names, so its ImageNet
// weights load after a conversion to safetensors) trained with our own shaders.
//
// The network is a list of nodes (conv, norm[+relu], max pool, add+relu, average pool,
// linear). Before anything runs, every activation, activation gradient, saved statistic and
// scratch tensor gets a lifetime over the step's schedule (forward nodes, then backward
// nodes in reverse) and an offset in ONE device arena from a first-fit planner: tensors
// whose lifetimes do not overlap share memory. So the peak device memory of a training
// step is known before it runs (plan()), and a configuration too large for the device
// fails at construction with the size it needs. The recorder's range tracking puts the
// barriers that aliasing needs.
#include <cstdint>
#include <string>
#include <vector>

#include "io/safetensors.h"
#include "nn/layers.h"
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

struct ResNetConfig {
  std::string arch;             // "resnet18", "resnet34", "resnet50", "resnet101", "tiny"
  bool bottleneck = false;      // Bottleneck blocks (expansion 4) instead of BasicBlock
  std::vector<int64_t> blocks;  // blocks per stage
  std::vector<int64_t> widths;  // per stage (bottleneck: inner width; output 4x)
  int64_t stem = 64;            // conv1's output channels
  int64_t in_channels = 3;
  int64_t outputs = 1000;  // fc's outputs
  NormKind norm = NormKind::Batch;
  int64_t groups = 32;  // group norm only (clamped to divide each width)
  // Values per image appended to the pooled features before fc (0 = none): the face
  // regressor's landmark input (trainer/train/train_step.h). Their weights are "fc_extra.weight"
  // [outputs, extra_inputs] beside torchvision's fc.*; no gradient flows to the values.
  int64_t extra_inputs = 0;
};
// InputError for an unknown name (lists the known ones).
ResNetConfig resnet_config(const std::string& arch, int64_t outputs, NormKind norm = NormKind::Batch);

struct ParamInfo {
  std::string name;  // torchvision's, e.g. "layer2.0.downsample.0.weight"
  Shape shape;
  int64_t offset;  // in the flat weight/gradient buffers (elements)
  bool decay;      // conv and linear weights; norms and biases are not decayed
};

struct MemoryPlan {
  uint64_t weights = 0;            // parameters + norm running statistics
  uint64_t gradients = 0;          // parameter gradients
  uint64_t optimizer = 0;          // AdamW moments (2x parameters)
  uint64_t arena = 0;              // planned peak of activations, their gradients, saved statistics, scratch
  uint64_t arena_unshared = 0;     // the same tensors without sharing (what the planner saved)
  uint64_t activations_saved = 0;  // forward tensors kept for backward (part of arena)
  uint64_t total() const { return weights + gradients + optimizer + arena; }
  int64_t tensors = 0;
  std::string describe() const;
};

class ResNet {
 public:
  // plan_only: build and plan without allocating device memory (to size big configurations).
  ResNet(vk::Context& ctx, ResNetConfig cfg, int64_t batch, int64_t height, int64_t width, bool plan_only = false);

  const ResNetConfig& config() const { return cfg_; }
  const MemoryPlan& plan() const { return plan_; }
  int64_t batch() const { return B_; }
  const std::vector<ParamInfo>& params() const { return params_; }
  int64_t param_count() const { return n_params_; }  // flat size (with alignment padding)
  int64_t decay_end() const { return decay_end_; }
  const Tensor& weights() const { return weights_; }
  const Tensor& grads() const { return grads_; }
  Tensor param(const std::string& name) const;
  Tensor grad(const std::string& name) const;

  const Tensor& input() const;        // f32[B, C, H, W], written by the caller
  const Tensor& extra_input() const;  // f32[B, extra_inputs], written by the caller (extra_inputs > 0)
  const Tensor& output() const;       // f32[B, outputs]
  const Tensor& output_grad() const;  // f32[B, outputs], written by the caller's loss
  double forward_flops() const;       // multiply-adds x 2 of the convolutions and fc

  // Kaiming-normal convolutions (fan out, like torchvision), norms weight 1 / bias 0, and a
  // zero final layer (so a regression head starts at its base values). Deterministic in seed.
  void init(uint64_t seed);
  // Training mode normalises with batch statistics but leaves the running statistics alone:
  // record_update_running_stats() folds them in after the step (gated, so a skipped step
  // changes nothing).
  void record_forward(vk::Recorder& rec, bool training) const;
  // gate: the optimiser's state (AdamW::state()); undefined = always apply.
  void record_update_running_stats(vk::Recorder& rec, const Tensor& gate = {}) const;
  // From output_grad() to every parameter gradient (the input's gradient is not computed).
  // Needs a training-mode forward recorded before it.
  void record_backward(vk::Recorder& rec) const;
  // Training forwards run so far (torchvision's num_batches_tracked); the trainer counts.
  int64_t batches_tracked = 0;

  // Double-precision CPU reference of one training-mode forward + MSE (weight 1) + backward
  // with the current weights, composed from the per-layer references of layers.h: the
  // output, the loss and the gradient in the layout of grads(). For tests (small networks).
  struct Reference {
    std::vector<double> output, grads;
    double loss = 0;
  };
  // extra: [B, extra_inputs] when the network has them.
  Reference reference_step(const std::vector<double>& input, const std::vector<double>& targets,
                           const std::vector<double>& extra = {}) const;

  // Parameters, running statistics and num_batches_tracked under torchvision's names.
  io::SafeTensors state_dict() const;
  // Every network tensor must be present with its shape, except names in `skip` (left as
  // they are: e.g. fc.* when starting from ImageNet weights). Names starting with "optim."
  // are ignored; any other unknown name is an error (a different architecture).
  void load_state_dict(const io::SafeTensors& st, const std::vector<std::string>& skip = {});

 private:
  enum class Op { Conv, Norm, MaxPool, AddRelu, AvgPool, Linear };
  struct Slot {
    Shape shape;
    DType dtype = DType::f32;
    std::string name;
    int first = 1 << 30, last = -1;
    bool saved = false;
    Tensor t;
  };
  struct Node {
    Op op;
    std::string name;
    int in = -1, in2 = -1, out = -1;
    int gin = -1, gin2 = -1, gout = -1;
    int tmp = -1, tmp2 = -1;  // where backward writes when another node already wrote gin / gin2
    ConvShape conv;
    NormShape norm;
    PoolShape pool;
    bool relu = false;
    int weight = -1, bias = -1, running_mean = -1, running_var = -1;  // param / buffer indices
    int weight2 = -1;  // Linear: the weights of in2 (the extra input), accumulated into out
    int saved = -1, saved2 = -1, scratch = -1;
  };
  int slot(Shape s, std::string name, DType d = DType::f32);
  int add_param(const std::string& name, Shape s, bool decay);
  int conv(const std::string& name, int x, int64_t cout, int64_t k, int64_t stride, int64_t pad);
  int norm(const std::string& name, int x, bool relu);
  void build();
  void plan_memory(bool plan_only);  // the steps below, in order
  void plan_gradients();
  void plan_lifetimes();
  uint64_t layout_parameters();
  std::vector<uint64_t> place_activations(uint64_t align_bytes);
  void allocate(const std::vector<uint64_t>& offsets);
  void use(int s, int at);
  Tensor target(const Node& n, int which) const;
  const Tensor& act(int slot) const { return slots_[slot].t; }
  int param_index(const std::string& name) const;
  Tensor weight_view(int i) const;  // params_[i] in weights_
  Tensor grad_view(int i) const;    // params_[i] in grads_
  Tensor buffer_view(int i) const;  // buffers_[i] in buffer_store_

  vk::Context& ctx_;
  ResNetConfig cfg_;
  int64_t B_, H_, W_;
  std::vector<Slot> slots_;
  std::vector<Node> nodes_;
  std::vector<ParamInfo> params_, buffers_;  // buffers_: running statistics (not optimised)
  int64_t n_params_ = 0, n_buffers_ = 0, decay_end_ = 0;
  int input_ = -1, extra_ = -1, output_ = -1, output_grad_ = -1;
  Tensor weights_, grads_, buffer_store_, always_ok_;
  MemoryPlan plan_;
};

}  // namespace auface::nn
