#include "train/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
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

std::string eta_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char b[32];
  std::snprintf(b, sizeof b, "%d:%02d:%02d", int(s / 3600), int(std::fmod(s, 3600) / 60), int(std::fmod(s, 60)));
  return b;
}

struct Validation {
  double landmark_rmse_px = 0, photometric = 0, vertex_error_mm = -1, mean_face_error_mm = -1, au_f1 = -1;
  // The same after a similarity (Umeyama: scale, rotation, translation) of each shape onto the
  // ground truth: one photo does not tell a face's size from its distance, and NoW aligns too.
  double aligned_error_mm = -1, mean_face_aligned_error_mm = -1;
  int64_t images = 0;
};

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

}  // namespace

RunSummary run_training(vk::Context& ctx, const TrainConfig& c, const RunOptions& o) {
  if (c.model.empty()) throw InputError("train: no face model ('model' in the config, or --model)");
  const model::FaceModel m = model::load_model(c.model);
  const data::Manifest train_all = data::read_manifest(c.train_manifest);
  const data::Manifest val =
      (c.val_manifest.empty() ? train_all : data::read_manifest(c.val_manifest)).select(c.val_split);
  // Each stage's training rows (its own manifest or the config's) and sampler, made up front:
  // a stage that cannot draw its batches fails now.
  std::vector<data::Manifest> trains;
  std::vector<data::Sampler> samplers;
  for (size_t i = 0; i < c.stages.size(); ++i) {
    const objective::Stage& s = c.stages[i];
    const std::string& file = s.manifest.empty() ? c.train_manifest : s.manifest;
    trains.push_back((s.manifest.empty() ? train_all : data::read_manifest(file)).select(c.train_split));
    if (trains.back().rows.empty())
      throw InputError("train: manifest '" + file + "' has no rows of split '" + c.train_split + "'");
    if (s.weights[objective::Term::Params] > 0)
      for (size_t r = 0; r < trains.back().rows.size(); ++r)
        if (trains.back().rows[r].params.empty())
          throw InputError("train: stage '" + s.name + "' has the params term, but the row of '" +
                           trains.back().rows[r].image + "' in '" + file +
                           "' has no \"params\" (ground truth): drop the term or use a synthetic manifest");
    try {
      samplers.emplace_back(trains.back(), data::sampling_from_name(s.sampling), c.batch, s.group,
                            c.seed + 1000003ull * i, s.mix);
    } catch (const InputError& e) { throw InputError("train: stage '" + s.name + "': " + e.what()); }
  }
  const fs::path run(o.out), ckdir = run / "checkpoints", metrics = run / "metrics.jsonl";
  if (!o.resume && !checkpoints(ckdir).empty())
    throw InputError("train: '" + o.out +
                     "' already holds checkpoints: pass --resume to continue, or choose another folder");

  const objective::FaceHead probe(ctx, m, c.size, 1);
  const nn::ResNetConfig rc = face_network_config(c.arch, probe.outputs(), c.norm, c.landmark_input);
  FaceTrainStep step(ctx, m, rc, c.batch, c.size,
                     nn::AdamWOptions{c.stages[0].lr, 0.9f, 0.999f, 1e-8f, c.weight_decay, c.max_grad_norm},
                     c.objective);
  step.net().init(c.seed);
  if (!c.pretrained.empty())
    step.net().load_state_dict(io::read_safetensors(c.pretrained), {"fc.weight", "fc.bias", "fc_extra.weight"});

  RunSummary sum;
  for (const auto& s : c.stages) sum.total_steps += s.steps;
  int64_t done = 0;
  if (o.resume) {
    for (const fs::path& p : checkpoints(ckdir)) {
      try {
        const auto meta = nn::load_checkpoint(p.string(), step.net(), &step.optimizer());
        if (meta.count("run.config_hash") && meta.at("run.config_hash") != c.hash)
          throw InputError("it was written with another config (hash " + meta.at("run.config_hash") + ", this one " +
                           c.hash + "); resume with the config it started with");
        done = std::stoll(meta.at("run.step"));
        sum.resumed_from = p.string();
        break;
      } catch (const InputError& e) {
        if (std::string(e.what()).find("another config") != std::string::npos)
          throw InputError("train: " + p.string() + ": " + e.what());
        std::fprintf(stderr, "auface: warning: checkpoint %s is not usable (%s); trying the previous one\n",
                     p.string().c_str(), e.what());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "auface: warning: checkpoint %s is not usable (%s); trying the previous one\n",
                     p.string().c_str(), e.what());
      }
    }
    if (sum.resumed_from.empty()) {
      if (!checkpoints(ckdir).empty())
        throw InputError("train: no checkpoint in '" + ckdir.string() + "' could be read");
      std::fprintf(stderr, "auface: no checkpoint in %s: starting from the beginning\n", ckdir.string().c_str());
      step.net().init(c.seed);
    } else {
      trim_metrics(metrics, done);
    }
  }
  fs::create_directories(ckdir);
  {  // the config the run uses, beside its results
    std::ifstream in(c.path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    io::write_atomically((run / "config.yaml").string(), [&](std::ostream& out) { out << ss.str(); });
  }
  std::ofstream log(metrics, std::ios::app);
  const data::LoadOptions lo{c.size, c.align, c.skin_mask};
  const auto t0 = Clock::now();
  auto window = t0;
  int64_t window_images = 0, steps_run = 0, rows_loaded = 0;
  std::string last_unreadable;
  int current = -1;
  // Global step g (1-based) -> stage and step within it.
  auto locate = [&](int64_t g, int& si, int64_t& t) {
    int64_t before = 0;
    for (si = 0; si < int(c.stages.size()); ++si) {
      if (g <= before + c.stages[size_t(si)].steps) break;
      before += c.stages[size_t(si)].steps;
    }
    t = g - 1 - before;
  };
  auto save = [&](int64_t g, int si) {
    const fs::path p = ckdir / checkpoint_name(g);
    nn::save_checkpoint(p.string(), step.net(), &step.optimizer(),
                        {{"run.step", std::to_string(g)},
                         {"run.stage", c.stages[size_t(si)].name},
                         {"run.config_hash", c.hash},
                         {"run.seed", std::to_string(c.seed)},
                         {"arch", c.arch},
                         {"run.size", std::to_string(c.size)},
                         {"run.norm", c.norm},
                         {"run.landmarks", c.landmark_input ? "true" : "false"},
                         {"run.model", c.model}});
    sum.last_checkpoint = p.string();
    const auto all = checkpoints(ckdir);
    for (size_t i = size_t(c.keep); i < all.size(); ++i) fs::remove(all[i]);
  };
  std::vector<std::vector<float>> gt_shapes;
  auto run_validation = [&](int64_t g) {
    if (val.rows.empty()) return;
    if (gt_shapes.empty()) gt_shapes = ground_truth_shapes(ctx, val, m, c);
    const Validation v = validate(step, val, gt_shapes, m, c, lo);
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
    log << j.dump() << "\n";
    log.flush();
    sum.val_landmark_rmse_px = v.landmark_rmse_px;
    sum.val_vertex_error_mm = v.vertex_error_mm;
    sum.mean_face_vertex_error_mm = v.mean_face_error_mm;
    sum.val_aligned_error_mm = v.aligned_error_mm;
    sum.mean_face_aligned_error_mm = v.mean_face_aligned_error_mm;
    sum.val_au_f1 = v.au_f1;
    if (!o.quiet)
      std::fprintf(stderr,
                   "\nvalidation at step %lld: landmark RMSE %.2f px, vertex error %.3f mm (mean face %.3f), aligned "
                   "%.3f mm (mean face %.3f), AU F1 %.3f\n",
                   (long long)g, v.landmark_rmse_px, v.vertex_error_mm, v.mean_face_error_mm, v.aligned_error_mm,
                   v.mean_face_aligned_error_mm, v.au_f1);
  };
  // The batch of global step g; with prefetch, the next one loads on a worker thread while
  // this step runs (one batch ahead: memory stays bounded; batches are pure functions of
  // their rows, so results do not change, only timing).
  auto batch_of = [&](int64_t g) {
    int si = 0;
    int64_t t = 0;
    locate(g, si, t);
    data::LoadOptions lg = lo;
    lg.group = samplers[size_t(si)].group();
    std::vector<std::string> skipped;
    data::Batch b = data::load_batch(trains[size_t(si)], samplers[size_t(si)].batch(t), m, lg, &skipped);
    b.skipped = std::move(skipped);
    if (c.landmark_noise_px > 0) {  // the network's landmark input only; a function of (seed, g)
      std::mt19937_64 r(c.seed * 0x9E3779B97F4A7C15ull + uint64_t(g));
      std::normal_distribution<float> n(0.0f, c.landmark_noise_px);
      for (const auto& l : b.landmarks) {
        std::vector<float> x = l;
        for (float& v : x) v += n(r);
        b.input_landmarks.push_back(std::move(x));
      }
    }
    return b;
  };
  std::future<data::Batch> next;
  if (o.prefetch && done + 1 <= sum.total_steps) next = std::async(std::launch::async, batch_of, done + 1);
  for (int64_t g = done + 1; g <= sum.total_steps; ++g) {
    int si = 0;
    int64_t t = 0;
    locate(g, si, t);
    const objective::Stage& s = c.stages[size_t(si)];
    data::Batch batch = o.prefetch ? next.get() : batch_of(g);
    if (o.prefetch && g + 1 <= sum.total_steps && (o.stop_after < 0 || g < o.stop_after))
      next = std::async(std::launch::async, batch_of, g + 1);
    if (si != current) {
      objective::ObjectiveOptions oo = c.objective;
      oo.identity_group = s.group;
      step.objective().set_options(oo);
      step.record(s.weights);
      current = si;
    }
    // Unreadable rows were replaced within their group (load_batch); each is reported once
    // per occurrence, and a dataset that is mostly unreadable stops the run.
    rows_loaded += c.batch;
    for (const std::string& why : batch.skipped) {
      ++sum.skipped_rows;
      last_unreadable = why;
      if (!o.quiet) std::fprintf(stderr, "\ntrain: warning: skipped an unreadable image: %s\n", why.c_str());
    }
    if (sum.skipped_rows * 2 > rows_loaded && rows_loaded >= 4 * c.batch)
      throw InputError("train: " + std::to_string(sum.skipped_rows) + " of the " + std::to_string(rows_loaded) +
                       " images loaded so far could not be read (last: " + last_unreadable +
                       "): the dataset is mostly unreadable; `auface data info MANIFEST` lists missing files");
    step.set_batch(batch);
    step.optimizer().set_lr(s.lr_at(int(t)));
    const StepResult r = step.run();
    ++steps_run;
    window_images += c.batch;
    if (g % c.log_every == 0 || g == sum.total_steps) {
      const auto now = Clock::now();
      const double ips = double(window_images) / std::max(1e-9, std::chrono::duration<double>(now - window).count());
      window = now;
      window_images = 0;
      nlohmann::json j = {{"step", g},
                          {"stage", s.name},
                          {"stage_step", t + 1},
                          {"loss", r.loss},
                          {"lr", r.optim.lr},
                          {"grad_norm", r.optim.grad_norm},
                          {"skipped", r.optim.skipped},
                          {"unreadable_images", sum.skipped_rows},
                          {"clipped", r.optim.clipped},
                          {"images_per_s", ips}};
      for (int k = 0; k < objective::kTerms; ++k)
        if (s.weights[objective::Term(k)] > 0) j[objective::term_name(objective::Term(k))] = r.terms[size_t(k)];
      log << j.dump() << "\n";
      log.flush();
      if (!o.quiet)
        std::fprintf(stderr, "\rtrain: stage %d/%zu (%s) step %lld/%d  %.1f img/s  ETA %s  loss %.5f  skipped %u   ",
                     si + 1, c.stages.size(), s.name.c_str(), (long long)(t + 1), s.steps, ips,
                     eta_text(double(sum.total_steps - g) * c.batch / std::max(ips, 1e-9)).c_str(), r.loss,
                     r.optim.skipped);
    }
    sum.skipped = r.optim.skipped;
    const bool stage_end = t + 1 == s.steps;
    if (g % c.checkpoint_every == 0 || stage_end) save(g, si);
    if (g % c.validate_every == 0 || g == sum.total_steps) run_validation(g);
    sum.steps = g;
    if (o.stop_after > 0 && g >= o.stop_after) break;
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  sum.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  sum.images_per_s = double(steps_run * c.batch) / std::max(1e-9, sum.seconds);
  if (sum.steps == 0) sum.steps = done;
  return sum;
}

}  // namespace auface::train
