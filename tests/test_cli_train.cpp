// `auface synth` and `auface train` as a user runs them: a small run of two stages on the test
// model; an interrupted and resumed run ends with the same bytes as an uninterrupted one, also
// when the process is killed (SIGKILL) at random moments; bad configs fail with the key named
// and nothing written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "cli_util.h"
#include "io/safetensors.h"
#include "model_fixtures.h"
#include "ops/au_losses.h"

namespace fs = std::filesystem;

namespace auface::test {
namespace {

// One folder per test: ctest runs the tests as separate processes, possibly at once.
fs::path work() {
  static const fs::path d = [] {
    const auto* t = ::testing::UnitTest::GetInstance()->current_test_info();
    const fs::path p = fs::path(::testing::TempDir()) / (std::string("cli_train_") + t->name());
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The test model, a synthetic set of it, and a two-stage config, made once.
const fs::path& config() {
  static const fs::path cfg = [] {
    const fs::path d = work();
    const std::string model = (d / "test.h5").string();
    EXPECT_EQ(run(kAuface + " model make-test -o " + model).status, 0);
    const Proc s = run(kAuface + " synth --model " + model + " -o " + (d / "synth").string() +
                       " --subjects 6 --frames 3 --size 32 --seed 2");
    EXPECT_EQ(s.status, 0) << s.out;
    std::ofstream c(d / "small.yaml");
    c << "model: test.h5\n"
         "network: {arch: tiny, norm: group, size: 32}\n"
         "data: {train: synth/manifest.jsonl, val: synth/manifest.jsonl, skin_mask: false}\n"
         "batch: 3\nseed: 4\n"
         "schedule: {log_every: 1, checkpoint_every: 2, keep: 2, validate_every: 4, validate_images: 3}\n"
         "stages:\n"
         "  - {name: one, sampling: triplets, group: 3, steps: 4, lr: 2.0e-3,\n"
         "     terms: {img: 1, lmk: 3.0e-2, id: 1.0e-2, sp_beta: 1.0e-4, params: 1.0e-2}}\n"
         "  - {name: two, sampling: labelled, steps: 4, lr: 1.0e-3, lr_floor: 0.5,\n"
         "     terms: {img: 1, lmk: 3.0e-2, au_label: 0.1, sp_alpha: 1.0e-4}}\n";
    return d / "small.yaml";
  }();
  return cfg;
}

std::string train_cmd(const fs::path& out, const std::string& extra = {}) {
  return kAuface + " train " + config().string() + " -o " + out.string() + " --quiet " + extra;
}

TEST(CliTrain, TrainsTwoStagesAndLogsEveryTerm) {
  const fs::path out = work() / "full";
  const Proc p = run(train_cmd(out));
  ASSERT_EQ(p.status, 0) << p.out;
  EXPECT_NE(p.out.find("8/8 steps"), std::string::npos) << p.out;
  EXPECT_TRUE(fs::exists(out / "checkpoints" / "step_00000008.safetensors"));
  EXPECT_TRUE(fs::exists(out / "checkpoints" / "step_00000006.safetensors"));
  EXPECT_FALSE(fs::exists(out / "checkpoints" / "step_00000004.safetensors")) << "only the last 2 are kept";
  EXPECT_TRUE(fs::exists(out / "config.yaml"));
  std::ifstream in(out / "metrics.jsonl");
  std::string line;
  int steps = 0, validations = 0;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    if (j.value("validation", false)) {
      ++validations;
      EXPECT_GT(j["vertex_error_mm"].get<double>(), 0.0);
      EXPECT_GT(j["mean_face_vertex_error_mm"].get<double>(), 0.0);
      EXPECT_GT(j["aligned_vertex_error_mm"].get<double>(), 0.0);
      EXPECT_GT(j["mean_face_aligned_vertex_error_mm"].get<double>(), 0.0);
      continue;
    }
    ++steps;
    for (const char* k : {"loss", "lr", "grad_norm", "skipped", "images_per_s", "img", "lmk"})
      EXPECT_TRUE(j.contains(k)) << k;
    EXPECT_EQ(j.contains("id"), j["stage"] == "one");
    EXPECT_EQ(j.contains("params"), j["stage"] == "one");
    EXPECT_EQ(j.contains("au_label"), j["stage"] == "two");
  }
  EXPECT_EQ(steps, 8);
  EXPECT_EQ(validations, 2);
}

TEST(CliTrain, ResumeIsBitIdenticalAndSurvivesKills) {
  const fs::path full = work() / "reference";
  ASSERT_EQ(run(train_cmd(full)).status, 0);
  const std::string want = bytes(full / "checkpoints" / "step_00000008.safetensors");
  ASSERT_FALSE(want.empty());
  {  // without prefetching the next batch: the same bytes (prefetch changes timing only)
    const fs::path out = work() / "no_prefetch";
    ASSERT_EQ(run(train_cmd(out, "--no-prefetch")).status, 0);
    EXPECT_EQ(bytes(out / "checkpoints" / "step_00000008.safetensors"), want) << "prefetching changed the result";
  }
  {  // stop after step 3 (last checkpoint: step 2), resume to the end
    const fs::path out = work() / "stopped";
    ASSERT_EQ(run(train_cmd(out, "--stop-after 3")).status, 0);
    EXPECT_FALSE(fs::exists(out / "checkpoints" / "step_00000004.safetensors"));
    EXPECT_EQ(run(train_cmd(out)).status, 2) << "a run folder with checkpoints needs --resume";
    const Proc p = run(train_cmd(out, "--resume"));
    ASSERT_EQ(p.status, 0) << p.out;
    EXPECT_NE(p.out.find("resumed from"), std::string::npos);
    EXPECT_EQ(bytes(out / "checkpoints" / "step_00000008.safetensors"), want) << "resumed weights and moments differ";
  }
  {  // SIGKILL at random moments (checkpoints are written every other step), then resume
    const fs::path out = work() / "killed";
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> when(0.4, 3.0);
    for (int k = 0; k < 3; ++k) {
      char t[32];
      std::snprintf(t, sizeof t, "%.2f", when(rng));
      run("timeout -s KILL " + std::string(t) + " " + train_cmd(out, k ? "--resume" : ""));
    }
    // A truncated newest checkpoint is reported and the previous one used.
    const fs::path ck = out / "checkpoints";
    std::vector<fs::path> all;
    if (fs::exists(ck))
      for (const auto& e : fs::directory_iterator(ck)) all.push_back(e.path());
    std::sort(all.begin(), all.end());
    bool truncated = false;
    if (all.size() >= 2) {
      fs::resize_file(all.back(), fs::file_size(all.back()) / 2);
      truncated = true;
    }
    const Proc p = run(train_cmd(out, "--resume"));
    ASSERT_EQ(p.status, 0) << p.out;
    if (truncated) { EXPECT_NE(p.out.find("not usable"), std::string::npos) << p.out; }
    EXPECT_EQ(bytes(ck / "step_00000008.safetensors"), want) << "killed and resumed run differs";
  }
}

// The network learns what it is shown: trained on six labelled images alone, it gives their
// AUs back in validation (the validation scores the head's own AU activations).
TEST(CliTrain, ANetworkLearnsTheAusOfItsTrainingImages) {
  config();
  {
    std::ifstream in(work() / "synth" / "manifest.jsonl");
    std::ofstream out(work() / "synth" / "six.jsonl");
    std::string line;
    for (int n = 0; n < 6 && std::getline(in, line);) {
      auto j = nlohmann::json::parse(line);
      if (j.value("split", "train") != "train") continue;
      out << j.dump() << "\n";
      ++n;
    }
  }
  const fs::path cfg = work() / "six.yaml", out = work() / "six_run";
  std::ofstream(cfg) << "model: test.h5\nnetwork: {arch: tiny, norm: group, size: 32}\n"
                        "data: {train: synth/six.jsonl, val: synth/six.jsonl, val_split: train, skin_mask: false}\n"
                        "batch: 6\nseed: 3\n"
                        "schedule: {log_every: 10, checkpoint_every: 100, keep: 1, validate_every: 100, "
                        "validate_images: 6}\n"
                        "stages:\n  - {name: aus, sampling: plain, steps: 100, lr: 3.0e-3, terms: {au_label: 1}}\n";
  const Proc p = run(kAuface + " train " + cfg.string() + " -o " + out.string() + " --quiet");
  ASSERT_EQ(p.status, 0) << p.out;
  std::ifstream in(out / "metrics.jsonl");
  std::string line;
  double f1 = -1, first_loss = -1, last_loss = -1;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    if (j.value("validation", false)) {
      f1 = j["au_f1"].get<double>();
    } else {
      last_loss = j["au_label"].get<double>();
      if (first_loss < 0) first_loss = last_loss;
    }
  }
  // The head's AU intensities are bounded at 0 (docs/network.md, "Face head"), so an absent AU's
  // label loss cannot fall below -log(1 - p(0)) = log(1 + exp(-tau / epsilon)): the loss falls
  // to the six rows' floor (measured: 0.04155 at step 10, 0.036446 at step 100, floor 0.036441),
  // not to 0 (unbounded, the absent AUs went negative: 0.0134 -> 8e-6).
  const std::vector<int32_t>& ids = test_model().au_ids;
  int coded = 0, absent = 0;
  {
    std::ifstream rows(work() / "synth" / "six.jsonl");
    for (std::string row; std::getline(rows, row);) {
      const nlohmann::json labels = nlohmann::json::parse(row)["au"];
      for (const auto& [id, v] : labels.items())
        if (std::find(ids.begin(), ids.end(), std::stoi(id)) != ids.end() && (v == 0 || v == 1))
          ++coded, absent += v == 0;
    }
  }
  ASSERT_GT(coded, absent);
  const ops::AuProbability f;  // the config's tau and epsilon
  const double floor = double(absent) / coded * std::log1p(std::exp(-double(f.tau) / f.eps));
  EXPECT_GE(last_loss, floor * (1 - 1e-3)) << "nothing below the bound's floor";
  EXPECT_LT(last_loss - floor, 0.2 * (first_loss - floor)) << "the label loss on six images falls to its floor";
  EXPECT_GT(f1, 0.8) << "validation on the training images finds their AUs";
}

TEST(CliTrain, BadConfigsFailWithTheKeyAndWriteNothing) {
  config();
  auto expect = [&](const std::string& yaml, const std::string& message) {
    const fs::path cfg = work() / "bad.yaml", out = work() / "bad_run";
    fs::remove_all(out);
    std::ofstream(cfg) << yaml;
    const Proc p = run(kAuface + " train " + cfg.string() + " -o " + out.string() + " --quiet");
    EXPECT_EQ(p.status, 2) << p.out;
    EXPECT_NE(p.out.find(message), std::string::npos) << p.out;
    EXPECT_FALSE(fs::exists(out)) << "nothing is written for a bad config";
  };
  const std::string head = "model: test.h5\ndata: {train: synth/manifest.jsonl}\nnetwork: {arch: tiny, size: 32}\n";
  expect(head + "stages:\n  - {steps: 2, terms: {img: 1}, momentum: 0.9}\n", "stages[0].momentum");
  expect(head + "stages:\n  - {steps: 2, terms: {lmk: -0.1}}\n", "stages[0].terms.lmk");
  expect(
      "model: test.h5\ndata: {train: synth/manifest.jsonl}\nnetwork: {arch: tiny, size: 32, landmark_noise: 1}\n"
      "stages:\n  - {steps: 2, terms: {img: 1}}\n",
      "'network.landmark_noise' needs 'network.landmarks: true'");
  expect("model: test.h5\ndata: {train: synth/none.jsonl}\nstages:\n  - {steps: 2, terms: {img: 1}}\n", "none.jsonl");
  expect(
      "model: test.h5\ndata: {train: synth/manifest.jsonl}\nnetwork: {arch: resnet50, size: 1024}\nbatch: 15\n"
      "stages:\n  - {steps: 2, terms: {img: 1}}\n",
      "needs");
  {  // the params term on rows without ground truth
    std::ifstream in(work() / "synth" / "manifest.jsonl");
    std::ofstream out(work() / "synth" / "no_params.jsonl");
    std::string line;
    while (std::getline(in, line)) {
      auto j = nlohmann::json::parse(line);
      j.erase("params");
      out << j.dump() << "\n";
    }
  }
  expect(
      "model: test.h5\ndata: {train: synth/no_params.jsonl}\nnetwork: {arch: tiny, size: 32}\nbatch: 3\n"
      "stages:\n  - {name: sup, steps: 2, terms: {lmk: 1, params: 1}}\n",
      "stage 'sup' has the params term");
  for (const char* stop : {"0", "-1"}) {  // a step count: refused before anything is written
    const fs::path out = work() / "bad_run";
    fs::remove_all(out);
    const Proc p = run(train_cmd(out, std::string("--stop-after ") + stop));
    EXPECT_EQ(p.status, 2) << p.out;
    EXPECT_NE(p.out.find("--stop-after"), std::string::npos) << p.out;
    EXPECT_FALSE(fs::exists(out));
  }
}

// The smallest AU intensity (an AUxx_r column) in an aus.csv, and how many values there are.
std::pair<double, int> smallest_intensity(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<bool> intensity;
  for (std::stringstream h(line); std::getline(h, line, ',');)
    intensity.push_back(line.rfind("AU", 0) == 0 && line.size() > 2 && line.substr(line.size() - 2) == "_r");
  double lowest = 1e30;
  int n = 0;
  while (std::getline(in, line)) {
    std::stringstream r(line);
    std::string cell;
    for (size_t c = 0; std::getline(r, cell, ','); ++c)
      if (c < intensity.size() && intensity[c]) lowest = std::min(lowest, std::stod(cell)), ++n;
  }
  return {lowest, n};
}

// A trained checkpoint on new images (the held-out subjects' frames, with their landmark
// files): every output of `auface fit`, the network's speed, and --refine from its prediction;
// no AU intensity below the head's bound (0), also from a checkpoint written before the bound
// (read with the bound and a warning).
TEST(CliTrain, ReconstructRunsACheckpointOnImages) {
  const fs::path out = work() / "run";
  ASSERT_EQ(run(train_cmd(out)).status, 0);
  const fs::path synth = work() / "synth" / "images";
  // The held-out subject's first two frames (synth writes a share of its images as JPEG).
  auto image_of = [&](const std::string& stem) {
    return fs::exists(synth / (stem + ".png")) ? (synth / (stem + ".png")).string()
                                               : (synth / (stem + ".jpg")).string();
  };
  const std::string imgs = image_of("s005_f00") + " " + image_of("s005_f01");
  const std::string lms = (synth / "s005_f00.pts").string() + " " + (synth / "s005_f01.pts").string();
  const std::string ck = (out / "checkpoints" / "step_00000008.safetensors").string();
  // --batch 1: a batch per photo, each photo read again in its turn.
  for (const std::string refine : {"0", "5"}) {
    const fs::path res = work() / ("reconstruct_" + refine);
    const Proc p = run(kAuface + " reconstruct --checkpoint " + ck + " " + imgs + " --landmarks " + lms + " -o " +
                       res.string() + " --batch " + (refine == "0" ? "2" : "1") + " --refine " + refine);
    ASSERT_EQ(p.status, 0) << p.out;
    for (const char* f :
         {"params.json", "aus.csv", "report.json", "mesh_0.obj", "overlay_1.png", "shape_1.png", "landmarks_1.pts"})
      EXPECT_TRUE(fs::exists(res / f)) << f;
    std::ifstream in(res / "report.json");
    const auto j = nlohmann::json::parse(in);
    EXPECT_GT(j["network_images_per_s"].get<double>(), 0.0);
    EXPECT_EQ(j["faces"].size(), 2u);
    EXPECT_EQ(j["refine_steps"].get<int>(), std::stoi(refine));
    EXPECT_FALSE(j["neutral"]["applied"].get<bool>());  // two photos given one by one: maybe two people
    EXPECT_LT(j["landmark_rmse_px"].get<double>(), 10.0);
    const auto [lowest, values] = smallest_intensity(res / "aus.csv");
    EXPECT_EQ(values, 2 * 7);  // two faces, the test model's AUs
    EXPECT_GE(lowest, 0.0) << "refine " << refine;
  }
  {  // one frame folder is one person's frames: the AUs from the person's neutral (here: the least of two)
    const fs::path frames = work() / "frames", res = work() / "reconstruct_folder";
    fs::remove_all(frames);
    fs::create_directories(frames);
    fs::copy_file(image_of("s005_f00"), frames / ("a" + fs::path(image_of("s005_f00")).extension().string()));
    fs::copy_file(image_of("s005_f01"), frames / ("b" + fs::path(image_of("s005_f01")).extension().string()));
    const Proc p = run(kAuface + " reconstruct --checkpoint " + ck + " " + frames.string() + " --landmarks " + lms +
                       " -o " + res.string() + " --neutral-min-faces 2 --neutral-quantile 0");
    ASSERT_EQ(p.status, 0) << p.out;
    const auto j = nlohmann::json::parse(std::ifstream(res / "report.json"));
    ASSERT_TRUE(j["neutral"]["applied"].get<bool>()) << j["neutral"];
    for (const auto& face : j["faces"])
      for (const auto& [au, v] : face["aus"].items()) {
        const double least = j["neutral"]["alpha"][au].get<double>();
        EXPECT_NEAR(v["intensity"].get<double>(), std::max(0.0, v["raw"].get<double>() - least), 1e-6) << au;
        EXPECT_GE(v["raw"].get<double>(), least - 1e-6) << au;
      }
  }
  {  // a checkpoint from before the bound: no run.alpha_* metadata
    io::SafeTensors st = io::read_safetensors(ck);
    ASSERT_EQ(st.metadata.at("run.alpha_min"), "0");
    ASSERT_EQ(st.metadata.at("run.alpha_max"), "inf");
    st.metadata.erase("run.alpha_min");
    st.metadata.erase("run.alpha_max");
    const fs::path old = work() / "old.safetensors", res = work() / "reconstruct_old";
    io::write_safetensors(old.string(), st);
    const Proc p = run(kAuface + " reconstruct --checkpoint " + old.string() + " " + imgs + " --landmarks " + lms +
                       " -o " + res.string());
    ASSERT_EQ(p.status, 0) << p.out;
    EXPECT_NE(p.out.find("before the network's AU intensities were bounded"), std::string::npos) << p.out;
    EXPECT_GE(smallest_intensity(res / "aus.csv").first, 0.0);
  }
  const Proc bad = run(kAuface + " reconstruct --checkpoint " + (work() / "small.yaml").string() + " " + imgs + " -o " +
                       (work() / "bad").string());
  EXPECT_EQ(bad.status, 2) << bad.out;
  EXPECT_FALSE(fs::exists(work() / "bad"));
}

// network.landmarks: the crop's landmarks feed the last layer as well. The checkpoint says so,
// `auface reconstruct` gives them (its outputs as before), `auface net forward` (an image only)
// refuses the checkpoint and names the command that runs it.
TEST(CliTrain, ALandmarkInputNetworkTrainsAndReconstructs) {
  config();
  const fs::path cfg = work() / "lm.yaml", out = work() / "lm_run";
  std::ofstream(cfg)
      << "model: test.h5\nnetwork: {arch: tiny, norm: group, size: 32, landmarks: true, landmark_noise: 0.5}\n"
         "data: {train: synth/manifest.jsonl, val: synth/manifest.jsonl, skin_mask: false}\n"
         "batch: 3\nseed: 4\n"
         "schedule: {log_every: 1, checkpoint_every: 2, keep: 2, validate_every: 4, validate_images: 3}\n"
         "stages:\n  - {name: one, steps: 4, lr: 2.0e-3, terms: {img: 1, lmk: 0.3, sp_beta: 5.0e-3}}\n";
  auto train = [&](const fs::path& o, const std::string& extra) {
    return run(kAuface + " train " + cfg.string() + " -o " + o.string() + " --quiet " + extra);
  };
  const Proc p = train(out, "");
  ASSERT_EQ(p.status, 0) << p.out;
  const fs::path ck = out / "checkpoints" / "step_00000004.safetensors";
  {  // the input's noise is a function of (seed, step): a stopped and resumed run ends the same
    const fs::path stopped = work() / "lm_stopped";
    ASSERT_EQ(train(stopped, "--stop-after 3").status, 0);
    ASSERT_EQ(train(stopped, "--resume").status, 0);
    EXPECT_EQ(bytes(stopped / "checkpoints" / "step_00000004.safetensors"), bytes(ck));
  }
  const fs::path synth = work() / "synth" / "images";
  const std::string img =
      fs::exists(synth / "s005_f00.png") ? (synth / "s005_f00.png").string() : (synth / "s005_f00.jpg").string();
  const fs::path res = work() / "lm_reconstruct";
  const Proc r = run(kAuface + " reconstruct --checkpoint " + ck.string() + " " + img + " --landmarks " +
                     (synth / "s005_f00.pts").string() + " -o " + res.string());
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* f : {"params.json", "aus.csv", "mesh_0.obj", "overlay_0.png"}) EXPECT_TRUE(fs::exists(res / f)) << f;
  std::ifstream in(res / "report.json");
  EXPECT_LT(nlohmann::json::parse(in)["landmark_rmse_px"].get<double>(), 10.0);
  const Proc f = run(kAuface + " net forward --checkpoint " + ck.string() + " " + img + " -o " +
                     (work() / "lm_forward.json").string());
  EXPECT_EQ(f.status, 2) << f.out;
  EXPECT_NE(f.out.find("auface reconstruct"), std::string::npos) << f.out;
  EXPECT_FALSE(fs::exists(work() / "lm_forward.json"));
}

// The learning bars of the shipped configs/synth-small.yaml, on ICT-FaceKit (skipped without
// it; CI has it): its data command, then its stage 1 as shipped and the first 150 steps of its
// stage 2 (about five minutes on 2 cores; the full run and its figures: docs/training.md).
// Held-out images: stage 1 takes the aligned vertex error 15 % below the mean face's (measured:
// 20 %) and the raw one 5 % (11 %); stage 2's label loss raises the AU F1 by 0.15 (0.42 -> 0.76).
// The training process runs without the validation layer (timing; its code paths are validated
// by the small runs above).
TEST(CliTrain, SynthSmallConfigLearnsIdentityAndAus) {
  AUFACE_REQUIRE_ICT();
  const fs::path d = work(), model = d / "ict.h5", synth = d / "synth-small";
  ASSERT_EQ(run(kAuface + " model import-ict " + ict_dir() + " -o " + model.string()).status, 0);
  const Proc s = run(kAuface + " synth --model " + model.string() + " -o " + synth.string() +
                     " --subjects 1000 --frames 3 --size 64 --val-share 0.1");
  ASSERT_EQ(s.status, 0) << s.out;
  std::string yaml = bytes(fs::path(AUFACE_CONFIGS_DIR) / "synth-small.yaml");
  auto replace = [&](const std::string& from, const std::string& to) {
    const size_t at = yaml.find(from);
    ASSERT_NE(at, std::string::npos) << "configs/synth-small.yaml no longer has '" << from << "'";
    yaml.replace(at, from.size(), to);
  };
  const std::string manifest = "../build/data/synth-small/manifest.jsonl";
  replace(manifest, (synth / "manifest.jsonl").string());
  replace(manifest, (synth / "manifest.jsonl").string());
  replace("    steps: 600", "    steps: 150");  // stage 2
  const size_t third = yaml.find("  - name: au-prior");
  ASSERT_NE(third, std::string::npos);
  yaml.erase(third);
  std::ofstream(d / "synth-small.yaml") << yaml;
  const fs::path out = d / "synth_small_run";
  const Proc t = run("env -u AUFACE_VALIDATION " + kAuface + " train " + (d / "synth-small.yaml").string() +
                     " --model " + model.string() + " -o " + out.string() + " --quiet");
  ASSERT_EQ(t.status, 0) << t.out;
  std::map<int64_t, nlohmann::json> val;
  std::ifstream in(out / "metrics.jsonl");
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j.value("validation", false)) val[j["step"].get<int64_t>()] = j;
  }
  ASSERT_TRUE(val.count(300) && val.count(450)) << "validations after stage 1 (step 300) and at step 450";
  const auto& one = val[300];
  EXPECT_LT(one["aligned_vertex_error_mm"].get<double>(),
            0.85 * one["mean_face_aligned_vertex_error_mm"].get<double>());
  EXPECT_LT(one["vertex_error_mm"].get<double>(), 0.95 * one["mean_face_vertex_error_mm"].get<double>());
  EXPECT_GT(val[450]["au_f1"].get<double>(), one["au_f1"].get<double>() + 0.15);
}

}  // namespace
}  // namespace auface::test

namespace auface::test {

// `auface report` over a fit (with its geometry and AU scores) and a training run, opened in
// a real browser: every chart draws (no blank canvas), no script error, a screenshot saved.
TEST(CliReport, OpensInChromiumWithChartsAndNoScriptErrors) {
  const fs::path d = work();
  const fs::path run_dir = d / "run";
  ASSERT_EQ(run(train_cmd(run_dir)).status, 0);
  const std::string model = (d / "test.h5").string();
  ASSERT_EQ(run(kAuface + " render --model " + model + " --size 96 -o " + (d / "face.png").string() +
                " --landmarks-out " + (d / "face.pts").string() + " --mesh-out " + (d / "face.obj").string())
                .status,
            0);
  const fs::path fit = d / "fit";
  const Proc f = run(kAuface + " fit --model " + model + " " + (d / "face.png").string() + " --landmarks " +
                     (d / "face.pts").string() + " --size 64 --landmark-steps 20 --photo-steps 20 -o " + fit.string());
  ASSERT_EQ(f.status, 0) << f.out;
  EXPECT_TRUE(fs::exists(fit / "neutral_0.obj"));
  const Proc g = run(kAuface + " eval geometry --model " + model + " --prediction " + fit.string() + " --scan " +
                     (d / "face.obj").string() + " --save-aligned -o " + (fit / "eval").string());
  ASSERT_EQ(g.status, 0) << g.out;
  {
    std::ofstream l(d / "labels.csv");
    l << "name,AU1,AU12\n" << (d / "face.png").string() << ",0,1\n";
  }
  const Proc a = run(kAuface + " eval aus " + (fit / "aus.csv").string() + " " + (d / "labels.csv").string() +
                     " --json " + (fit / "eval" / "aus.json").string());
  ASSERT_EQ(a.status, 0) << a.out;

  const fs::path html = d / "report.html";
  const Proc r = run(kAuface + " report " + fit.string() + " " + run_dir.string() + " " + (fit / "eval").string() +
                     " -o " + html.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const std::string page = bytes(html);
  EXPECT_NE(page.find("Chart.js v4.4.1"), std::string::npos) << "the library is inlined";
  EXPECT_EQ(page.find("src=\"http"), std::string::npos) << "nothing is fetched";
  EXPECT_EQ(run(kAuface + " report " + (d / "nothing").string() + " -o " + (d / "x.html").string()).status, 2);
  EXPECT_FALSE(fs::exists(d / "x.html"));

  const Browser b = open_in_chromium(html, d / "report.png");
  if (!b.found) {
    if (std::getenv("CI")) FAIL() << "CI must have Chromium (.ci/run installs it)";
    GTEST_SKIP() << "Chromium not installed (apt-get install chromium): the report was written but not opened";
  }
  const std::string status = b.report_status();
  // 1 fit loss + 1 AU bars, 4 training charts, 1 cumulative curve + 1 heat map, 1 F1 bars.
  EXPECT_EQ(status, "ok canvases=9") << status;
  EXPECT_EQ(b.dom.out.find("Uncaught"), std::string::npos) << b.dom.out.substr(0, 4000);
  EXPECT_TRUE(fs::exists(d / "report.png")) << b.log.out;
}

}  // namespace auface::test
