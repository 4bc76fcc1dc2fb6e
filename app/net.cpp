// auface net ...: the CNN regressor: inspect its memory plan, create a checkpoint (optionally
// from torchvision ImageNet weights), run it on an image.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "error.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/safetensors.h"
#include "model/face_model.h"
#include "nn/checkpoint.h"
#include "nn/resnet.h"
#include "objective/head.h"
#include "render/face_renderer.h"
#include "train/checkpoint_info.h"
#include "train/train_step.h"

namespace auface::app {

namespace {

nn::NormKind norm_kind(const std::string& s) {
  if (s == "batch") return nn::NormKind::Batch;
  if (s == "group") return nn::NormKind::Group;
  throw InputError("--norm: '" + s + "' is not batch or group");
}

// The network's input: ImageNet-normalised NCHW (train::normalise_into, as training sees it).
std::vector<float> image_tensor(const io::Image& img) {
  std::vector<float> t(size_t(3 * img.width * img.height));
  train::normalise_into(img, t.data());
  return t;
}

struct NetInfoCommand {
  std::string arch = "resnet50", model, norm = "batch";
  int64_t outputs = 0, batch = 30, size = 224;
  bool json = false;
  DeviceOptions dev;
};

int run_net_info(const NetInfoCommand& o) {
  vk::Context ctx(context_options(o.dev));
  int64_t outputs = o.outputs ? o.outputs : 1000;
  if (!o.model.empty()) outputs = objective::FaceHead(ctx, model::load_model(o.model), o.size, 1).outputs();
  const nn::ResNet r(ctx, nn::resnet_config(o.arch, outputs, norm_kind(o.norm)), o.batch, o.size, o.size, true);
  int64_t params = 0;
  for (const auto& p : r.params()) params += shape_numel(p.shape);
  const auto& p = r.plan();
  if (o.json) {
    std::printf("%s\n", nlohmann::json{{"arch", o.arch},
                                       {"outputs", outputs},
                                       {"parameters", params},
                                       {"tensors", r.params().size()},
                                       {"batch", o.batch},
                                       {"size", o.size},
                                       {"forward_gflop", r.forward_flops() / 1e9},
                                       {"memory_bytes",
                                        {{"total", p.total()},
                                         {"weights", p.weights},
                                         {"gradients", p.gradients},
                                         {"optimizer", p.optimizer},
                                         {"arena", p.arena},
                                         {"arena_unshared", p.arena_unshared},
                                         {"kept_for_backward", p.activations_saved}}}}
                            .dump(2)
                            .c_str());
  } else {
    std::printf("%s: %lld parameters in %zu tensors, %lld outputs; forward %.2f GFLOP at batch %lld, %lldx%lld\n",
                o.arch.c_str(), (long long)params, r.params().size(), (long long)outputs, r.forward_flops() / 1e9,
                (long long)o.batch, (long long)o.size, (long long)o.size);
    std::printf("training step memory: %s\n", p.describe().c_str());
  }
  return 0;
}

void register_net_info(CLI::App& parent_app, Action& action) {
  auto o = std::make_shared<NetInfoCommand>();
  CLI::App* c = parent_app.add_subcommand("info", "Parameters and the planned device memory of one training step");
  c->add_option("--arch", o->arch, "resnet18 | resnet34 | resnet50 | resnet101 | tiny");
  c->add_option("--model", o->model, "Face model whose parameters the head regresses (sets --outputs)")
      ->check(CLI::ExistingFile);
  c->add_option("--outputs", o->outputs, "Outputs of the last layer (default: 1000, or from --model)");
  c->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 65535));
  c->add_option("--size", o->size, "Input image size (square)")->check(CLI::Range(16, 4096));
  c->add_option("--norm", o->norm, "batch | group");
  c->add_flag("--json", o->json, "Print JSON");
  add_device_options(*c, o->dev);
  c->callback([o, &action] { action = [o] { return run_net_info(*o); }; });
}

void register_net_init(CLI::App& parent_app, Action& action) {
  struct Opt {
    std::string arch = "resnet50", model, from, out, norm = "batch";
    int64_t size = 224;
    uint64_t seed = 0;
    DeviceOptions dev;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* c =
      parent_app.add_subcommand("init", "A new checkpoint: Kaiming init (or torchvision weights) and a zero face head");
  c->add_option("--arch", o->arch, "resnet18 | resnet34 | resnet50 | resnet101 | tiny");
  c->add_option("--model", o->model, "Face model the head regresses (sizes the last layer)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--from", o->from,
                "torchvision weights as safetensors (tools/torch_to_safetensors.py); fc.* is skipped")
      ->check(CLI::ExistingFile);
  c->add_option("--size", o->size, "Input image size the head's pose is scaled for")->check(CLI::Range(16, 4096));
  c->add_option("--norm", o->norm, "batch | group");
  c->add_option("--seed", o->seed, "Initialisation seed");
  c->add_option("-o,--output", o->out, "Checkpoint to write (.safetensors)")->required();
  add_device_options(*c, o->dev);
  c->callback([o, &action] {
    action = [o] {
      vk::Context ctx(context_options(o->dev));
      const auto m = model::load_model(o->model);
      const objective::FaceHead head(ctx, m, o->size, 1);
      nn::ResNet r(ctx, nn::resnet_config(o->arch, head.outputs(), norm_kind(o->norm)), 1, o->size, o->size);
      r.init(o->seed);
      if (!o->from.empty()) r.load_state_dict(io::read_safetensors(o->from), {"fc.weight", "fc.bias"});
      nn::save_checkpoint(o->out, r, nullptr);
      std::printf("wrote %s (%s, %lld outputs%s)\n", o->out.c_str(), o->arch.c_str(), (long long)head.outputs(),
                  o->from.empty() ? "" : (", backbone from " + o->from).c_str());
      return 0;
    };
  });
}

struct NetForwardCommand {
  std::string checkpoint, image, model, out, arch, norm;
  int64_t outputs = 0;
  DeviceOptions dev;
};

int run_net_forward(const NetForwardCommand& o) {
  const io::SafeTensors st = io::read_safetensors(o.checkpoint);
  auto meta = [&](const char* k) -> std::string {
    if (std::string(k) == "arch" && !o.arch.empty()) return o.arch;
    if (std::string(k) == "outputs" && o.outputs > 0) return std::to_string(o.outputs);
    if (std::string(k) == "norm" && !o.norm.empty()) return o.norm;
    if (std::string(k) == "norm" && !st.metadata.count("norm")) return "batch";
    auto it = st.metadata.find(k);
    if (it == st.metadata.end())
      throw InputError(o.checkpoint + ": metadata '" + k + "' is missing (not an auface checkpoint)");
    return it->second;
  };
  // A checkpoint of `auface train` says its head's range of AU intensities (older ones: [0, inf)).
  objective::AlphaBounds alpha;
  const bool trained = st.metadata.count("run.step") > 0;
  const train::CheckpointInfo info =
      trained ? train::read_checkpoint_info(st.metadata, o.checkpoint) : train::CheckpointInfo{};
  if (trained) alpha = info.alpha;
  if (trained && info.landmarks)
    throw InputError(o.checkpoint +
                     ": this network also reads the face's 68 landmarks (network.landmarks); run it with "
                     "`auface reconstruct`, which finds them");
  const io::Image img = io::read_image_rgb(o.image);
  if (img.width != img.height)
    throw InputError(o.image + ": the network takes square images (crop it to the face first)");
  vk::Context ctx(context_options(o.dev));
  const int64_t outputs = std::stoll(meta("outputs"));
  nn::ResNet r(ctx, nn::resnet_config(meta("arch"), outputs, norm_kind(meta("norm"))), 1, img.height, img.width);
  r.load_state_dict(st);
  Tensor input = r.input();
  input.upload(image_tensor(img));
  vk::Recorder rec(ctx);
  rec.begin();
  r.record_forward(rec, false);
  rec.end();
  rec.run();
  const auto raw = r.output().download<float>();
  for (float v : raw)
    if (!std::isfinite(v)) throw Error("the network's output is not finite (a corrupt checkpoint?)");
  nlohmann::json j;
  if (!o.model.empty()) {
    const auto m = model::load_model(o.model);
    const objective::FaceHead head(ctx, m, img.width, 1, alpha);
    if (head.outputs() != outputs)
      throw InputError(o.checkpoint + ": " + std::to_string(outputs) + " outputs, the face head of " + o.model +
                       " needs " + std::to_string(head.outputs()));
    const auto rho = head.decode_row(raw);
    render::FaceParams p;
    auto take = [&](const std::string& g) {
      for (const auto& gr : head.groups())
        if (gr.name == g) return std::vector<float>(rho.begin() + gr.first, rho.begin() + gr.first + gr.width);
      return std::vector<float>();
    };
    p.pose = take("pose"), p.beta = take("beta"), p.eta = take("eta"), p.alpha = take("alpha");
    p.delta = take("delta"), p.gamma = take("gamma");
    j = render::params_to_json(p, m);
  } else {
    j = {{"outputs", raw}};
  }
  io::write_json(o.out, j);
  std::printf("wrote %s\n", o.out.c_str());
  return 0;
}

void register_net_forward(CLI::App& parent_app, Action& action) {
  auto o = std::make_shared<NetForwardCommand>();
  CLI::App* c =
      parent_app.add_subcommand("forward", "Run a checkpoint on an image (evaluation mode, ImageNet normalisation)");
  c->add_option("--checkpoint", o->checkpoint, "Checkpoint (.safetensors)")->required()->check(CLI::ExistingFile);
  c->add_option("image", o->image, "Square RGB image of the network's input size")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--model", o->model, "Face model: decode the output into render parameters (auface render --params)")
      ->check(CLI::ExistingFile);
  c->add_option("-o,--output", o->out, "JSON to write: raw outputs, or face parameters with --model")->required();
  c->add_option("--arch", o->arch,
                "Architecture, for weights without auface metadata (e.g. converted torchvision ones)");
  c->add_option("--outputs", o->outputs, "Outputs of the last layer, likewise");
  c->add_option("--norm", o->norm, "batch | group, likewise");
  add_device_options(*c, o->dev);
  c->callback([o, &action] { action = [o] { return run_net_forward(*o); }; });
}

}  // namespace

void register_net(CLI::App& app, Action& action) {
  CLI::App* net = app.add_subcommand("net", "The CNN regressor (ResNet encoders): memory plan, checkpoints, inference");
  net->require_subcommand(1);
  register_net_info(*net, action);
  register_net_init(*net, action);
  register_net_forward(*net, action);
}

}  // namespace auface::app
