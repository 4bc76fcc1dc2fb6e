#include "train/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "au/detect.h"
#include "data/dataset.h"
#include "error.h"
#include "eval/geometry.h"
#include "io/atomic_file.h"
#include "io/safetensors.h"
#include "model/face_model.h"
#include "nn/checkpoint.h"
#include "render/face_renderer.h"
#include "train/checkpoint_info.h"
#include "train/train_step.h"

namespace fs = std::filesystem;

namespace auface::train {

namespace {

using Clock = std::chrono::steady_clock;

std::string checkpoint_name(int64_t step) {
  char b[40];
  std::snprintf(b, sizeof b, "step_%08lld.safetensors", (long long)step);
  return b;
}

// Checkpoints of a run, newest first.
std::vector<fs::path> checkpoints(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!io::path_exists(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("step_", 0) == 0 && e.path().extension() == ".safetensors") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end(), [](const fs::path& a, const fs::path& b) { return a.filename() > b.filename(); });
  return out;
}

// Keeps the metrics lines up to `step` (a resumed run rewrites what came after its checkpoint).
void trim_metrics(const fs::path& file, int64_t step) {
  if (!io::path_exists(file)) return;
  std::ifstream in(file);
  std::string line, kept;
  while (std::getline(in, line)) {
    try {
      if (nlohmann::json::parse(line).value("step", int64_t(0)) <= step) kept += line + "\n";
    } catch (const nlohmann::json::exception&) {
      break;  // a line cut by a kill: everything after it is dropped
    }
  }
  in.close();
  io::write_atomically(file.string(), [&](std::ostream& o) { o << kept; });
}

// Ground-truth shapes of the validation rows that have parameters (empty otherwise), rendered
// once per run.
std::vector<std::vector<float>> ground_truth_shapes(vk::Context& ctx, const data::Manifest& val,
                                                    const model::FaceModel& m, const TrainConfig& c) {
  const int64_t n = std::min<int64_t>(c.validate_images, int64_t(val.rows.size()));
  ops::RasterOptions ro;
  ro.width = ro.height = c.size;
  render::FaceRenderer gt(ctx, m, 1, ro);
  std::vector<std::vector<float>> out(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    const data::Sample& s = val.rows[size_t(i)];
    if (s.params.empty()) continue;
    std::ifstream in(s.params);
    gt.render({render::params_from_json(nlohmann::json::parse(in), m, c.size)});
    out[size_t(i)] = gt.shape(0);
  }
  return out;
}

// The first validate_images rows of the validation manifest, in batches of the step's size
// (the last batch padded with its first row; padded rows are not counted).
Validation validate(FaceTrainStep& step, const data::Manifest& val, const std::vector<std::vector<float>>& gt_shapes,
                    const model::FaceModel& m, const TrainConfig& c, const data::LoadOptions& lo) {
  Validation v;
  const int64_t n = std::min<int64_t>(c.validate_images, int64_t(val.rows.size())), B = step.batch();
  objective::LossWeights w;
  w[objective::Term::Image] = 1.0f;
  w[objective::Term::Landmark] = 1.0f;
  double se = 0, photo = 0, verr = 0, merr = 0, averr = 0, amerr = 0;
  const std::vector<double> mean_face(m.mean.begin(), m.mean.end());
  // Mean distance of the vertices of `shape` to `gt` after the similarity that fits them best.
  auto aligned = [&](const std::vector<double>& shape, const std::vector<double>& gt) {
    const eval::Similarity t = eval::procrustes(shape.data(), gt.data(), int64_t(m.vertices));
    double e = 0;
    for (int64_t k = 0; k < m.vertices; ++k) {
      const auto p = t.apply(shape.data() + 3 * k);
      e += std::sqrt(std::pow(p[0] - gt[size_t(3 * k)], 2) + std::pow(p[1] - gt[size_t(3 * k + 1)], 2) +
                     std::pow(p[2] - gt[size_t(3 * k + 2)], 2));
    }
    return e;
  };
  int64_t with_gt = 0, photo_batches = 0;
  std::vector<int> pred;
  std::vector<float> labels;
  const size_t V = size_t(m.vertices);
  for (int64_t first = 0; first < n; first += B) {
    std::vector<size_t> rows;
    for (int64_t i = 0; i < B; ++i) rows.push_back(size_t(first + i < n ? first + i : first));
    const data::Batch b = data::load_batch(val, rows, m, lo);
    step.set_batch(b);
    const StepResult r = step.predict(w);
    photo += r.terms[size_t(objective::Term::Image)];
    ++photo_batches;
    // The render chain ran from the head's coefficients: the shape and landmarks are the
    // renderer's outputs, the AU activations the head's (the renderer's own coefficient buffer
    // is not what it drew).
    render::FaceRenderer& rr = step.objective().renderer();
    const auto alpha = step.head().group("alpha").download<float>();
    for (int64_t i = 0; i < B && first + i < n; ++i) {
      const auto lm = rr.landmarks_2d(i);
      for (size_t k = 0; k < lm.size(); ++k) se += std::pow(double(lm[k]) - b.landmarks[size_t(i)][k], 2);
      const std::vector<float> a(alpha.begin() + i * m.au_count(), alpha.begin() + (i + 1) * m.au_count());
      const au::Detection d = au::detect(a, c.objective.au_probability);
      pred.insert(pred.end(), d.occurrence.begin(), d.occurrence.end());
      labels.insert(labels.end(), b.au_labels[size_t(i)].begin(), b.au_labels[size_t(i)].end());
      const auto& sg = gt_shapes[rows[size_t(i)]];
      if (sg.empty()) continue;
      const auto sp = rr.shape(i);
      for (size_t k = 0; k < V; ++k) {
        double d2 = 0, d0 = 0;
        for (int ax = 0; ax < 3; ++ax) {
          d2 += std::pow(double(sp[3 * k + ax]) - sg[3 * k + ax], 2);
          d0 += std::pow(double(m.mean[3 * k + ax]) - sg[3 * k + ax], 2);
        }
        verr += std::sqrt(d2);
        merr += std::sqrt(d0);
      }
      const std::vector<double> gt(sg.begin(), sg.end());
      averr += aligned(std::vector<double>(sp.begin(), sp.end()), gt);
      amerr += aligned(mean_face, gt);
      ++with_gt;
    }
  }
  v.images = n;
  v.landmark_rmse_px = std::sqrt(se / double(std::max<int64_t>(1, n) * model::kLandmarks));
  v.photometric = photo / double(std::max<int64_t>(1, photo_batches));
  if (with_gt > 0) {
    v.vertex_error_mm = verr / double(with_gt * int64_t(V)) * model::mm_per_unit(m);
    v.mean_face_error_mm = merr / double(with_gt * int64_t(V)) * model::mm_per_unit(m);
    v.aligned_error_mm = averr / double(with_gt * int64_t(V)) * model::mm_per_unit(m);
    v.mean_face_aligned_error_mm = amerr / double(with_gt * int64_t(V)) * model::mm_per_unit(m);
  }
  const auto scores = au::score(pred, labels, m.au_count());
  bool any = false;
  for (const auto& s : scores) any |= s.tp + s.fn > 0;
  if (any) v.au_f1 = au::average_f1(scores);
  return v;
}

// Global step g (1-based) -> its stage and the 0-based step within it.
struct Position {
  int stage = 0;
  int64_t step = 0;
};
Position locate(const TrainConfig& c, int64_t g) {
  Position p;
  int64_t before = 0;
  for (p.stage = 0; p.stage < int(c.stages.size()); ++p.stage) {
    if (g <= before + c.stages[size_t(p.stage)].steps) break;
    before += c.stages[size_t(p.stage)].steps;
  }
  p.step = g - 1 - before;
  return p;
}

// Each stage's training rows (its own manifest or the config's) and sampler, made up front so
// that a stage that cannot draw its batches fails before the first step; the batch of a global
// step is a pure function of it, so prefetching changes timing only.
class BatchSource {
 public:
  BatchSource(const TrainConfig& c, const data::Manifest& train_all, const model::FaceModel& m)
      : c_(c), m_(m), lo_{c.size, c.align, c.skin_mask} {
    for (size_t i = 0; i < c.stages.size(); ++i) {
      const objective::Stage& s = c.stages[i];
      const std::string& file = s.manifest.empty() ? c.train_manifest : s.manifest;
      trains_.push_back((s.manifest.empty() ? train_all : data::read_manifest(file)).select(c.train_split));
      check_rows(s, trains_.back(), file, c.train_split);
      try {
        samplers_.emplace_back(trains_.back(), data::sampling_from_name(s.sampling), c.batch, s.group,
                               c.seed + 1000003ull * i, s.mix);
      } catch (const InputError& e) { throw InputError("train: stage '" + s.name + "': " + e.what()); }
    }
  }
  const data::LoadOptions& load_options() const { return lo_; }

  // The batch of global step g: the stage's sampler, the loader, and the landmark input's noise.
  data::Batch load(int64_t g) const {
    const Position p = locate(c_, g);
    data::LoadOptions lg = lo_;
    lg.group = samplers_[size_t(p.stage)].group();
    std::vector<std::string> skipped;
    data::Batch b =
        data::load_batch(trains_[size_t(p.stage)], samplers_[size_t(p.stage)].batch(p.step), m_, lg, &skipped);
    b.skipped = std::move(skipped);
    if (c_.landmark_noise_px > 0) {  // the network's landmark input only; a function of (seed, g)
      std::mt19937_64 r(c_.seed * 0x9E3779B97F4A7C15ull + uint64_t(g));
      std::normal_distribution<float> n(0.0f, c_.landmark_noise_px);
      for (const auto& l : b.landmarks) {
        std::vector<float> x = l;
        for (float& v : x) v += n(r);
        b.input_landmarks.push_back(std::move(x));
      }
    }
    return b;
  }

  // Prefetch: batch g starts loading on a worker thread (one batch ahead: memory stays
  // bounded), and take(g) returns it.
  void start(int64_t g) {
    next_ = std::async(std::launch::async, [this, g] { return load(g); });
  }
  data::Batch take(int64_t g) { return next_.valid() ? next_.get() : load(g); }

 private:
  static void check_rows(const objective::Stage& s, const data::Manifest& rows, const std::string& file,
                         const std::string& split) {
    if (rows.rows.empty()) throw InputError("train: manifest '" + file + "' has no rows of split '" + split + "'");
    if (s.weights[objective::Term::Params] > 0)
      for (const data::Sample& r : rows.rows)
        if (r.params.empty())
          throw InputError("train: stage '" + s.name + "' has the params term, but the row of '" + r.image + "' in '" +
                           file + "' has no \"params\" (ground truth): drop the term or use a synthetic manifest");
  }
  const TrainConfig& c_;
  const model::FaceModel& m_;
  data::LoadOptions lo_;
  std::vector<data::Manifest> trains_;
  std::vector<data::Sampler> samplers_;
  std::future<data::Batch> next_;
};

// The run folder's checkpoints: written with the run's CheckpointInfo, the newest `keep` kept,
// and the newest usable one loaded on resume.
class CheckpointStore {
 public:
  CheckpointStore(const fs::path& dir, const TrainConfig& c) : dir_(dir), c_(c) {}
  bool empty() const { return checkpoints(dir_).empty(); }

  std::string save(int64_t g, int stage, FaceTrainStep& step) const {
    CheckpointInfo info;
    info.arch = c_.arch, info.size = c_.size, info.norm = c_.norm, info.landmarks = c_.landmark_input;
    info.model = c_.model, info.step = g, info.stage = c_.stages[size_t(stage)].name;
    info.config_hash = c_.hash, info.seed = c_.seed, info.alpha = c_.alpha;
    const fs::path p = dir_ / checkpoint_name(g);
    nn::save_checkpoint(p.string(), step.net(), &step.optimizer(), to_metadata(info));
    const auto all = checkpoints(dir_);
    for (size_t i = size_t(c_.keep); i < all.size(); ++i) fs::remove(all[i]);
    return p.string();
  }

  // Loads the newest checkpoint that reads, into the step's network and optimiser; returns its
  // path and step ({"", 0} when the folder has none). A checkpoint that does not read is
  // reported and the previous one tried; one of another config ends the run (ConfigMismatch).
  std::pair<std::string, int64_t> resume(FaceTrainStep& step, RunEvents* events) const {
    const std::vector<fs::path> all = checkpoints(dir_);
    for (const fs::path& p : all) {
      try {
        const CheckpointInfo info =
            read_checkpoint_info(nn::load_checkpoint(p.string(), step.net(), &step.optimizer()), p.string());
        if (!info.config_hash.empty() && info.config_hash != c_.hash)
          throw ConfigMismatch("train: " + p.string() + ": it was written with another config (hash " +
                               info.config_hash + ", this one " + c_.hash +
                               "); resume with the config it started with");
        return {p.string(), info.step};
      } catch (const ConfigMismatch&) { throw; } catch (const std::exception& e) {
        if (events)
          events->warning("checkpoint " + p.string() + " is not usable (" + e.what() + "); trying the previous one");
      }
    }
    if (!all.empty()) throw InputError("train: no checkpoint in '" + dir_.string() + "' could be read");
    return {"", 0};
  }

 private:
  fs::path dir_;
  const TrainConfig& c_;
};

// metrics.jsonl: one JSON line per logged step and per validation, flushed as written.
class MetricsLog {
 public:
  explicit MetricsLog(const fs::path& file) : out_(file, std::ios::app) {}
  void write(const nlohmann::json& j) {
    out_ << j.dump() << "\n";
    out_.flush();
  }

 private:
  std::ofstream out_;
};

nlohmann::json validation_line(int64_t g, const Validation& v) {
  nlohmann::json j = {{"step", g},
                      {"validation", true},
                      {"images", v.images},
                      {"landmark_rmse_px", v.landmark_rmse_px},
                      {"photometric", v.photometric}};
  if (v.vertex_error_mm >= 0) {
    j["vertex_error_mm"] = v.vertex_error_mm, j["mean_face_vertex_error_mm"] = v.mean_face_error_mm;
    j["aligned_vertex_error_mm"] = v.aligned_error_mm;
    j["mean_face_aligned_vertex_error_mm"] = v.mean_face_aligned_error_mm;
  }
  if (v.au_f1 >= 0) j["au_f1"] = v.au_f1;
  return j;
}

nlohmann::json step_line(int64_t g, const objective::Stage& s, int64_t t, const StepResult& r, int64_t unreadable,
                         double ips) {
  nlohmann::json j = {{"step", g},
                      {"stage", s.name},
                      {"stage_step", t + 1},
                      {"loss", r.loss},
                      {"lr", r.optim.lr},
                      {"grad_norm", r.optim.grad_norm},
                      {"skipped", r.optim.skipped},
                      {"unreadable_images", unreadable},
                      {"clipped", r.optim.clipped},
                      {"images_per_s", ips}};
  for (int k = 0; k < objective::kTerms; ++k)
    if (s.weights[objective::Term(k)] > 0) j[objective::term_name(objective::Term(k))] = r.terms[size_t(k)];
  return j;
}

// One training run: its inputs checked and its network made on construction, then execute().
class Run {
 public:
  Run(vk::Context& ctx, const TrainConfig& c, const RunOptions& o)
      : ctx_(ctx),
        c_(c),
        o_(o),
        m_(load_face_model(c)),
        train_all_(data::read_manifest(c.train_manifest)),
        val_((c.val_manifest.empty() ? train_all_ : data::read_manifest(c.val_manifest)).select(c.val_split)),
        batches_(c, train_all_, m_),
        run_(o.out),
        store_(run_ / "checkpoints", c) {
    if (!o.resume && !store_.empty())
      throw InputError("train: '" + o.out +
                       "' already holds checkpoints: pass --resume to continue, or choose another folder");
    const objective::FaceHead probe(ctx, m_, c.size, 1);
    step_ = std::make_unique<FaceTrainStep>(
        ctx, m_, face_network_config(c.arch, probe.outputs(), c.norm, c.landmark_input), c.batch, c.size,
        nn::AdamWOptions{c.stages[0].lr, 0.9f, 0.999f, 1e-8f, c.weight_decay, c.max_grad_norm}, c.objective,
        vk::Timing::None, c.alpha);
    step_->net().init(c.seed);
    if (!c.pretrained.empty())
      step_->net().load_state_dict(io::read_safetensors(c.pretrained), {"fc.weight", "fc.bias", "fc_extra.weight"});
    for (const auto& s : c.stages) sum_.total_steps += s.steps;
  }

  RunSummary execute() {
    const int64_t done = o_.resume ? resume() : 0;
    io::make_folder(run_ / "checkpoints", "the run's checkpoints");
    copy_config();
    MetricsLog log(run_ / "metrics.jsonl");
    const auto t0 = Clock::now();
    window_ = t0;
    int64_t steps_run = 0;
    if (o_.prefetch && done + 1 <= sum_.total_steps) batches_.start(done + 1);
    for (int64_t g = done + 1; g <= sum_.total_steps; ++g) {
      run_step(g, log);
      ++steps_run;
      sum_.steps = g;
      if (o_.stop_after > 0 && g >= o_.stop_after) break;
    }
    if (o_.events) o_.events->finished();
    sum_.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    sum_.images_per_s = double(steps_run * c_.batch) / std::max(1e-9, sum_.seconds);
    if (sum_.steps == 0) sum_.steps = done;
    return sum_;
  }

 private:
  static model::FaceModel load_face_model(const TrainConfig& c) {
    if (c.model.empty()) throw InputError("train: no face model ('model' in the config, or --model)");
    return model::load_model(c.model);
  }

  int64_t resume() {
    const auto [path, step] = store_.resume(*step_, o_.events);
    if (path.empty()) {
      if (o_.events)
        o_.events->notice("no checkpoint in " + (run_ / "checkpoints").string() + ": starting from the beginning");
      step_->net().init(c_.seed);
      return 0;
    }
    sum_.resumed_from = path;
    trim_metrics(run_ / "metrics.jsonl", step);
    return step;
  }

  void copy_config() const {  // the config the run uses, beside its results
    std::ifstream in(c_.path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    io::write_atomically((run_ / "config.yaml").string(), [&](std::ostream& out) { out << ss.str(); });
  }

  void run_step(int64_t g, MetricsLog& log);
  void account_unreadable(const data::Batch& batch);
  void log_step(int64_t g, const Position& p, const StepResult& r, MetricsLog& log);
  void run_validation(int64_t g, MetricsLog& log);

  vk::Context& ctx_;
  const TrainConfig& c_;
  const RunOptions& o_;
  const model::FaceModel m_;
  const data::Manifest train_all_, val_;
  BatchSource batches_;
  const fs::path run_;
  CheckpointStore store_;
  std::unique_ptr<FaceTrainStep> step_;
  RunSummary sum_;
  int current_stage_ = -1;
  Clock::time_point window_;
  int64_t window_images_ = 0, rows_loaded_ = 0;
  std::string last_unreadable_;
  std::vector<std::vector<float>> gt_shapes_;
};

void Run::run_step(int64_t g, MetricsLog& log) {
  const Position p = locate(c_, g);
  const objective::Stage& s = c_.stages[size_t(p.stage)];
  const data::Batch batch = batches_.take(g);
  if (o_.prefetch && g + 1 <= sum_.total_steps && (o_.stop_after < 0 || g < o_.stop_after)) batches_.start(g + 1);
  if (p.stage != current_stage_) {
    objective::ObjectiveOptions oo = c_.objective;
    oo.identity_group = s.group;
    step_->objective().set_options(oo);
    step_->record(s.weights);
    current_stage_ = p.stage;
  }
  account_unreadable(batch);
  step_->set_batch(batch);
  step_->optimizer().set_lr(s.lr_at(int(p.step)));
  const StepResult r = step_->run();
  window_images_ += c_.batch;
  if (g % c_.log_every == 0 || g == sum_.total_steps) log_step(g, p, r, log);
  sum_.skipped = r.optim.skipped;
  const bool stage_end = p.step + 1 == s.steps;
  if (g % c_.checkpoint_every == 0 || stage_end) sum_.last_checkpoint = store_.save(g, p.stage, *step_);
  if (g % c_.validate_every == 0 || g == sum_.total_steps) run_validation(g, log);
}

// Unreadable rows were replaced within their group (load_batch); each is reported once per
// occurrence, and a dataset that is mostly unreadable stops the run.
void Run::account_unreadable(const data::Batch& batch) {
  rows_loaded_ += c_.batch;
  for (const std::string& why : batch.skipped) {
    ++sum_.skipped_rows;
    last_unreadable_ = why;
    if (o_.events) o_.events->unreadable(why);
  }
  if (sum_.skipped_rows * 2 > rows_loaded_ && rows_loaded_ >= 4 * c_.batch)
    throw InputError("train: " + std::to_string(sum_.skipped_rows) + " of the " + std::to_string(rows_loaded_) +
                     " images loaded so far could not be read (last: " + last_unreadable_ +
                     "): the dataset is mostly unreadable; `auface data info MANIFEST` lists missing files");
}

void Run::log_step(int64_t g, const Position& p, const StepResult& r, MetricsLog& log) {
  const objective::Stage& s = c_.stages[size_t(p.stage)];
  const auto now = Clock::now();
  const double ips = double(window_images_) / std::max(1e-9, std::chrono::duration<double>(now - window_).count());
  window_ = now;
  window_images_ = 0;
  log.write(step_line(g, s, p.step, r, sum_.skipped_rows, ips));
  if (o_.events) {
    StepProgress sp;
    sp.stage = p.stage, sp.stages = int(c_.stages.size()), sp.stage_name = s.name;
    sp.stage_step = p.step + 1, sp.stage_steps = s.steps, sp.images_per_s = ips;
    sp.eta_seconds = double(sum_.total_steps - g) * c_.batch / std::max(ips, 1e-9);
    sp.loss = r.loss, sp.skipped = r.optim.skipped;
    o_.events->progress(sp);
  }
}

void Run::run_validation(int64_t g, MetricsLog& log) {
  if (val_.rows.empty()) return;
  if (gt_shapes_.empty()) gt_shapes_ = ground_truth_shapes(ctx_, val_, m_, c_);
  const Validation v = validate(*step_, val_, gt_shapes_, m_, c_, batches_.load_options());
  log.write(validation_line(g, v));
  sum_.val_landmark_rmse_px = v.landmark_rmse_px;
  sum_.val_vertex_error_mm = v.vertex_error_mm;
  sum_.mean_face_vertex_error_mm = v.mean_face_error_mm;
  sum_.val_aligned_error_mm = v.aligned_error_mm;
  sum_.mean_face_aligned_error_mm = v.mean_face_aligned_error_mm;
  sum_.val_au_f1 = v.au_f1;
  if (o_.events) o_.events->validated(g, v);
}

}  // namespace

RunSummary run_training(vk::Context& ctx, const TrainConfig& c, const RunOptions& o) {
  return Run(ctx, c, o).execute();
}

}  // namespace auface::train
