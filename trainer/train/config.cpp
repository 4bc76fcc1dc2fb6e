#include "train/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "error.h"
#include "io/atomic_file.h"

namespace fs = std::filesystem;

namespace auface::train {

namespace {

// A YAML mapping whose keys are checked against the known ones as they are read.
class Node {
 public:
  Node(YAML::Node n, std::string where) : n_(std::move(n)), where_(std::move(where)) {
    if (n_ && !n_.IsMap()) throw InputError("config: '" + where_ + "' must be a mapping of keys");
  }
  bool has(const std::string& k) const { return n_ && n_[k]; }
  template <class T>
  T get(const std::string& k, T fallback) const {
    if (!has(k)) return fallback;
    seen_.insert(k);
    try {
      return n_[k].as<T>();
    } catch (const YAML::Exception&) {
      throw InputError("config: '" + key(k) + "' has the wrong type (" + n_[k].Scalar() + ")");
    }
  }
  Node child(const std::string& k) const {
    seen_.insert(k);
    return Node(n_ ? n_[k] : YAML::Node(), key(k));
  }
  YAML::Node raw(const std::string& k) const {
    seen_.insert(k);
    return n_[k];
  }
  std::string key(const std::string& k) const { return where_.empty() ? k : where_ + "." + k; }
  void check_all_known() const {
    if (!n_) return;
    for (const auto& kv : n_) {
      if (!kv.first.IsScalar())
        throw InputError("config: " + (where_.empty() ? std::string("the top level") : "'" + where_ + "'") +
                         " has a key that is not a plain name (a list or mapping used as a key)");
      const std::string k = kv.first.Scalar();
      if (!seen_.count(k)) throw InputError("config: unknown key '" + key(k) + "' (docs/training.md lists the keys)");
    }
  }

 private:
  YAML::Node n_;
  std::string where_;
  mutable std::set<std::string> seen_;
};

std::string hash_hex(const std::string& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)h);
  return b;
}

std::string resolve(const fs::path& dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (dir / p).lexically_normal().string();
}

void positive(int64_t v, const std::string& key) {
  if (v < 1) throw InputError("config: '" + key + "' must be >= 1 (got " + std::to_string(v) + ")");
}

}  // namespace

namespace {

// network: the encoder, its input size and its landmark input.
void read_network(const Node& top, const fs::path& dir, TrainConfig& c) {
  const Node n = top.child("network");
  c.arch = n.get<std::string>("arch", c.arch);
  const std::string norm = n.get<std::string>("norm", nn::norm_name(c.norm));
  c.size = n.get<int64_t>("size", c.size);
  c.pretrained = resolve(dir, n.get<std::string>("pretrained", ""));
  c.landmark_input = n.get<bool>("landmarks", c.landmark_input);
  c.landmark_noise_px = n.get<float>("landmark_noise", c.landmark_noise_px);
  c.alpha.lower = n.get<float>("alpha_min", c.alpha.lower);
  c.alpha.upper = n.get<float>("alpha_max", c.alpha.upper);
  n.check_all_known();
  if (!std::isfinite(c.alpha.lower) || std::isnan(c.alpha.upper) || !(c.alpha.upper > c.alpha.lower))
    throw InputError("config: 'network.alpha_min' must be a finite number below 'network.alpha_max'");
  if (!(c.landmark_noise_px >= 0) || !std::isfinite(c.landmark_noise_px))
    throw InputError("config: 'network.landmark_noise' must be a number of pixels >= 0");
  if (c.landmark_noise_px > 0 && !c.landmark_input)
    throw InputError("config: 'network.landmark_noise' needs 'network.landmarks: true'");
  if (c.size < 32 || c.size > 1024) throw InputError("config: 'network.size' must be in [32, 1024]");
  if (norm != "batch" && norm != "group") throw InputError("config: 'network.norm' must be batch or group");
  c.norm = nn::norm_kind(norm);
}

// data: the manifests, their splits, and how crops are made.
void read_data(const Node& top, const fs::path& dir, TrainConfig& c) {
  const Node n = top.child("data");
  c.train_manifest = resolve(dir, n.get<std::string>("train", ""));
  c.val_manifest = resolve(dir, n.get<std::string>("val", ""));
  c.train_split = n.get<std::string>("train_split", c.train_split);
  c.val_split = n.get<std::string>("val_split", c.val_split);
  c.align = n.get<bool>("align", c.align);
  c.skin_mask = n.get<bool>("skin_mask", c.skin_mask);
  n.check_all_known();
  if (c.train_manifest.empty()) throw InputError("config: 'data.train' (a manifest) is missing");
  for (const std::string* m : {&c.train_manifest, &c.val_manifest})
    if (!m->empty() && !io::path_exists(*m))
      throw InputError("config: manifest '" + *m + "' does not exist (make one with `auface synth`)");
}

// optim: AdamW's weight decay and the gradient clipping.
void read_optim(const Node& top, TrainConfig& c) {
  const Node n = top.child("optim");
  c.weight_decay = n.get<float>("weight_decay", c.weight_decay);
  c.max_grad_norm = n.get<float>("max_grad_norm", c.max_grad_norm);
  n.check_all_known();
  if (!(c.weight_decay >= 0) || !(c.max_grad_norm >= 0)) throw InputError("config: 'optim' values must be >= 0");
}

// objective: the options of the shared objective.
void read_objective(const Node& top, const fs::path& dir, TrainConfig& c) {
  const Node n = top.child("objective");
  c.objective.landmark_weights = n.get<std::string>("landmark_weights", c.objective.landmark_weights);
  c.objective.au_probability.tau = n.get<float>("tau", c.objective.au_probability.tau);
  c.objective.au_probability.eps = n.get<float>("epsilon", c.objective.au_probability.eps);
  c.objective.prior_file = resolve(dir, n.get<std::string>("prior", ""));
  n.check_all_known();
  if (!(c.objective.au_probability.eps > 0)) throw InputError("config: 'objective.epsilon' must be > 0");
}

// schedule: logging, checkpoints and validation.
void read_schedule(const Node& top, TrainConfig& c) {
  const Node n = top.child("schedule");
  c.log_every = n.get<int64_t>("log_every", c.log_every);
  c.checkpoint_every = n.get<int64_t>("checkpoint_every", c.checkpoint_every);
  c.keep = n.get<int64_t>("keep", c.keep);
  c.validate_every = n.get<int64_t>("validate_every", c.validate_every);
  c.validate_images = n.get<int64_t>("validate_images", c.validate_images);
  n.check_all_known();
  for (auto [v, k] : {std::pair{c.log_every, "schedule.log_every"},
                      {c.checkpoint_every, "schedule.checkpoint_every"},
                      {c.keep, "schedule.keep"},
                      {c.validate_every, "schedule.validate_every"},
                      {c.validate_images, "schedule.validate_images"}})
    positive(v, k);
}

// One entry of stages (Algorithm 1's stages: steps, learning rate, sampling, loss weights).
objective::Stage read_stage(const Node& n, size_t i, const fs::path& dir, int64_t batch) {
  objective::Stage s;
  s.name = n.get<std::string>("name", "stage" + std::to_string(i + 1));
  s.steps = n.get<int>("steps", 0);
  positive(s.steps, n.key("steps"));
  s.lr = n.get<float>("lr", 1e-4f);
  s.lr_floor = n.get<float>("lr_floor", 1.0f);
  if (!(s.lr > 0) || !(s.lr_floor >= 0 && s.lr_floor <= 1))
    throw InputError("config: '" + n.key("lr") + "' must be > 0 and 'lr_floor' in [0, 1]");
  s.sampling = n.get<std::string>("sampling", "plain");
  s.group = n.get<int64_t>("group", s.sampling == "mixed" ? 1 : 3);
  if (n.has("mix")) {
    const Node mixn = n.child("mix");
    const YAML::Node raw = n.raw("mix");
    for (const auto& kv : raw) {
      if (!kv.first.IsScalar())
        throw InputError("config: '" + n.key("mix") + "' has a key that is not a plain source name");
      const std::string src = kv.first.Scalar();
      const double w = mixn.get<double>(src, 0.0);
      if (!(w > 0) || !std::isfinite(w)) throw InputError("config: '" + mixn.key(src) + "' must be a share > 0");
      s.mix[src] = w;
    }
    mixn.check_all_known();
  }
  s.manifest = resolve(dir, n.get<std::string>("train", ""));
  if (!s.manifest.empty() && !io::path_exists(s.manifest))
    throw InputError("config: manifest '" + s.manifest + "' of '" + n.key("train") + "' does not exist");
  const Node terms = n.child("terms");
  if (!n.has("terms")) throw InputError("config: '" + n.key("terms") + "' (the loss weights) is missing");
  for (int t = 0; t < objective::kTerms; ++t) {
    const char* name = objective::term_name(objective::Term(t));
    const float v = terms.get<float>(name, 0.0f);
    if (!(v >= 0) || !std::isfinite(v))
      throw InputError("config: '" + terms.key(name) + "' must be a finite weight >= 0");
    s.weights[objective::Term(t)] = v;
  }
  terms.check_all_known();
  if (s.weights[objective::Term::Temporal] > 0)
    throw InputError("config: '" + terms.key("temporal") +
                     "' smooths the frames of a fitted sequence (auface fit --w-temporal); training batches are "
                     "not sequences: drop it");
  n.check_all_known();
  if (s.sampling != "plain" && s.sampling != "triplets" && s.sampling != "labelled" && s.sampling != "mixed")
    throw InputError("config: '" + n.key("sampling") + "' must be plain, triplets, labelled or mixed");
  if (s.sampling == "triplets" && (s.group < 2 || batch % s.group))
    throw InputError("config: '" + n.key("group") + "' must be >= 2 and divide the batch of " + std::to_string(batch));
  if (s.sampling == "mixed" && (s.group < 1 || batch % s.group))
    throw InputError("config: '" + n.key("group") + "' must be >= 1 and divide the batch of " + std::to_string(batch));
  if ((s.sampling == "mixed") != !s.mix.empty())
    throw InputError("config: '" + n.key("mix") + "' (a share per source) goes with sampling: mixed, and only there");
  const bool grouped = s.sampling == "triplets" || (s.sampling == "mixed" && s.group >= 2);
  if (s.weights[objective::Term::Identity] > 0 && !grouped)
    throw InputError("config: '" + terms.key("id") +
                     "' needs groups of one subject (sampling: triplets, or mixed with group >= 2)");
  return s;
}

TrainConfig interpret(const YAML::Node& root, const std::string& path, const std::string& text) {
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  TrainConfig c;
  c.path = path;
  c.hash = hash_hex(text);
  const Node top(root, "");
  c.model = resolve(dir, top.get<std::string>("model", ""));
  read_network(top, dir, c);
  read_data(top, dir, c);
  c.batch = top.get<int64_t>("batch", c.batch);
  positive(c.batch, "batch");
  c.seed = top.get<uint64_t>("seed", c.seed);
  read_optim(top, c);
  read_objective(top, dir, c);
  read_schedule(top, c);
  const YAML::Node stages = top.raw("stages");
  if (!stages || !stages.IsSequence() || stages.size() == 0)
    throw InputError("config: 'stages' must be a list of stages");
  for (size_t i = 0; i < stages.size(); ++i)
    c.stages.push_back(read_stage(Node(stages[i], "stages[" + std::to_string(i) + "]"), i, dir, c.batch));
  top.check_all_known();
  return c;
}

}  // namespace

TrainConfig read_config(const std::string& path) {
  if (!io::path_exists(path))
    throw InputError("config '" + path + "' cannot be read (configs/synth-small.yaml is an example)");
  const std::string text = io::read_text_file(path, io::kMaxSmallText, "config");
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) { throw InputError("config '" + path + "' is not valid YAML: " + e.what()); }
  try {
    return interpret(root, path, text);
  } catch (const YAML::Exception& e) {
    // A shape the checks above did not foresee (yaml-cpp throws on a bad conversion or a
    // node of the wrong kind): still the config's fault, named as such.
    throw InputError("config '" + path + "' has a value of the wrong kind: " + e.what() +
                     " (docs/training.md lists the keys)");
  }
}

}  // namespace auface::train
