// Training data (trainer/data/dataset.h, trainer/data/synth.h) and configs (trainer/train/config.h): the
// manifest round trip and its errors, the sampler's determinism and triplets, synthetic rows
// that agree with their ground truth, and configs that fail with the key named.
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "data/dataset.h"
#include "data/synth.h"
#include "io/landmarks.h"
#include "model_fixtures.h"
#include "render/face_renderer.h"
#include "train/config.h"
#include "vk_test.h"

namespace fs = std::filesystem;

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=DataTest.*): VkTest fails any validation message.
class DataTest : public VkTest {};

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("data_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream o(p);
  o << s;
}

// A synthetic set of the test model, made once: 6 subjects x 4 frames at 48 x 48.
const fs::path& synth_set() {
  static const fs::path dir = [] {
    const fs::path d = fresh_dir("synth");
    data::SynthOptions o;
    o.subjects = 6, o.frames = 4, o.size = 48, o.seed = 5, o.val_share = 0.34;
    data::synthesize(shared_context(), test_model(), d.string(), o);
    return d;
  }();
  return dir;
}

TEST_F(DataTest, SynthRowsAgreeWithTheirGroundTruth) {
  const data::Manifest m = data::read_manifest((synth_set() / "manifest.jsonl").string());
  ASSERT_EQ(m.rows.size(), 24u);
  EXPECT_EQ(m.select("val").rows.size(), 8u);  // floor(0.34 x 6) = 2 subjects
  std::set<std::string> val_subjects, train_subjects;
  for (const auto& r : m.rows) (r.split == "val" ? val_subjects : train_subjects).insert(r.subject);
  for (const auto& s : val_subjects) EXPECT_FALSE(train_subjects.count(s)) << "subject-exclusive split";
  // The JPEG augmentation: a share of the images are JPEG files (and readable as such).
  int jpeg = 0;
  for (const auto& r : m.rows) jpeg += fs::path(r.image).extension() == ".jpg";
  EXPECT_GT(jpeg, 0);
  EXPECT_LT(jpeg, 24);
  // Render a row's stored parameters again: its landmark file is what they project to.
  const auto& row = m.rows[5];
  std::ifstream in(row.params);
  const auto p = render::params_from_json(nlohmann::json::parse(in), test_model(), 48);
  ops::RasterOptions ro;
  ro.width = ro.height = 48;
  render::FaceRenderer r(ctx(), test_model(), 1, ro);
  r.render({p});
  const auto lm = io::read_landmarks(row.landmarks_file), want = r.landmarks_2d(0);
  ASSERT_EQ(lm.size(), want.size());
  for (size_t i = 0; i < lm.size(); ++i) ASSERT_NEAR(lm[i], want[i], 1e-3) << i;
  // Labels: coded entries are 0 / 1 and agree with the stored AU activations; some are unknown.
  size_t coded = 0, total = 0;
  for (const auto& rr : m.rows) {
    std::ifstream pin(rr.params);
    const auto q = render::params_from_json(nlohmann::json::parse(pin), test_model(), 48);
    for (size_t k = 0; k < test_model().au_ids.size(); ++k) {
      ++total;
      const auto it = rr.au.find(test_model().au_ids[k]);
      if (it == rr.au.end()) continue;
      ++coded;
      EXPECT_EQ(it->second, q.alpha[k] > 0 ? 1 : 0);
    }
  }
  EXPECT_LT(coded, total);
  EXPECT_GT(coded, total / 2);
}

TEST(Manifest, RoundTripsAndNamesTheLineOfABadRow) {
  const fs::path d = fresh_dir("manifest");
  data::Sample s;
  s.image = (d / "a.png").string();
  s.subject = s.sequence = "x";
  s.frame = 3;
  s.landmarks.assign(136, 1.5f);
  s.au = {{1, 0}, {12, 1}};
  s.split = "val";
  s.fold = 2;
  data::write_manifest((d / "m.jsonl").string(), {s, s});
  const auto m = data::read_manifest((d / "m.jsonl").string());
  ASSERT_EQ(m.rows.size(), 2u);
  EXPECT_EQ(m.rows[1].image, s.image);
  EXPECT_EQ(m.rows[1].au, s.au);
  EXPECT_EQ(m.rows[1].fold, 2);
  EXPECT_EQ(m.select("val", 2).rows.size(), 2u);
  EXPECT_EQ(m.select("train").rows.size(), 0u);
  write_text(d / "bad.jsonl", "{\"image\": \"a.png\"}\n{\"image\": \"b.png\", \"au\": {\"12\": 3}}\n");
  try {
    data::read_manifest((d / "bad.jsonl").string());
    FAIL() << "an AU value of 3 was accepted";
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("bad.jsonl:2"), std::string::npos) << e.what(); }
  write_text(d / "bad2.jsonl", "{\"image\": \"a.png\", \"colour\": 1}\n");
  EXPECT_THROW(data::read_manifest((d / "bad2.jsonl").string()), InputError);
  EXPECT_THROW(data::read_manifest((d / "missing.jsonl").string()), InputError);
}

TEST(Sampler, IsAFunctionOfSeedAndIndexAndTripletsShareASubject) {
  data::Manifest m;
  for (int s = 0; s < 5; ++s)
    for (int f = 0; f < 4; ++f) {
      data::Sample r;
      r.subject = "s" + std::to_string(s);
      r.image = r.subject + "_" + std::to_string(f);
      if (f % 2 == 0) r.au[12] = 1;
      m.rows.push_back(r);
    }
  const data::Sampler a(m, data::Sampling::Triplets, 6, 3, 11), b(m, data::Sampling::Triplets, 6, 3, 11);
  EXPECT_EQ(a.batches_per_epoch(), 2);
  std::set<std::vector<size_t>> distinct;
  for (int64_t i = 0; i < 10; ++i) {
    const auto x = a.batch(i);
    EXPECT_EQ(x, b.batch(i)) << "same seed, same batch " << i;
    ASSERT_EQ(x.size(), 6u);
    for (int g = 0; g < 2; ++g) {
      std::set<size_t> rows;
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(m.rows[x[size_t(g * 3 + k)]].subject, m.rows[x[size_t(g * 3)]].subject) << "a triplet of one subject";
        rows.insert(x[size_t(g * 3 + k)]);
      }
      EXPECT_EQ(rows.size(), 3u) << "three different images";
    }
    distinct.insert(x);
  }
  EXPECT_GT(distinct.size(), 5u);
  const data::Sampler c(m, data::Sampling::Triplets, 6, 3, 12);
  bool differs = false;
  for (int64_t i = 0; i < 4; ++i) differs |= c.batch(i) != a.batch(i);
  EXPECT_TRUE(differs) << "another seed, other batches";
  const data::Sampler l(m, data::Sampling::Labelled, 4, 3, 1);
  for (int64_t i = 0; i < 6; ++i)
    for (size_t r : l.batch(i)) EXPECT_FALSE(m.rows[r].au.empty());
  EXPECT_THROW(data::Sampler(m, data::Sampling::Triplets, 6, 4, 1), InputError);  // 4 does not divide 6
  EXPECT_THROW(data::Sampler(m, data::Sampling::Plain, 21, 3, 1), InputError);    // more than the rows
}

// Mixed batches: each batch takes its share of same-subject groups from each source, every
// source cycling through its own epochs; a share of a source no row has is an error.
TEST(Sampler, MixedBatchesTakeTheirShareFromEachSource) {
  data::Manifest m;
  for (int s = 0; s < 9; ++s)
    for (int f = 0; f < 3; ++f) {
      data::Sample r;
      r.source = s < 3 ? "small" : "large";
      r.subject = r.source + std::to_string(s);
      r.image = r.subject + "_" + std::to_string(f);
      m.rows.push_back(r);
    }
  const std::map<std::string, double> mix = {{"small", 1.0}, {"large", 2.0}};
  const data::Sampler a(m, data::Sampling::Mixed, 9, 3, 4, mix), b(m, data::Sampling::Mixed, 9, 3, 4, mix);
  EXPECT_EQ(a.batches_per_epoch(), 3) << "the large source's 6 subjects, 2 per batch";
  std::set<std::string> small_seen;
  for (int64_t i = 0; i < 6; ++i) {
    const auto x = a.batch(i);
    EXPECT_EQ(x, b.batch(i));
    ASSERT_EQ(x.size(), 9u);
    int small = 0;
    for (int g = 0; g < 3; ++g) {
      const auto& first = m.rows[x[size_t(g * 3)]];
      for (int k = 0; k < 3; ++k) EXPECT_EQ(m.rows[x[size_t(g * 3 + k)]].subject, first.subject) << "one subject";
      small += first.source == "small";
      if (first.source == "small") small_seen.insert(first.subject);
    }
    EXPECT_EQ(small, 1) << "a third of each batch from the small source (batch " << i << ")";
  }
  EXPECT_EQ(small_seen.size(), 3u) << "the small source cycles through all its subjects";
  // Plain rows mixed by source (group 1).
  const data::Sampler p(m, data::Sampling::Mixed, 4, 1, 4, {{"small", 1.0}, {"large", 1.0}});
  int small = 0;
  for (size_t r : p.batch(0)) small += m.rows[r].source == "small";
  EXPECT_EQ(small, 2);
  EXPECT_THROW(data::Sampler(m, data::Sampling::Mixed, 9, 3, 4, {{"celeba", 1.0}}), InputError);  // no such rows
  EXPECT_THROW(data::Sampler(m, data::Sampling::Mixed, 9, 3, 4), InputError);                     // mixed needs shares
  EXPECT_THROW(data::Sampler(m, data::Sampling::Plain, 9, 3, 4, mix), InputError);                // shares need mixed
}

// A missing and a corrupt image: with a `skipped` list the batch keeps its size, each bad row
// replaced by the next readable row of its group, and both are named; without it, an error.
TEST(Loader, UnreadableImagesAreReplacedInTheirGroupAndCounted) {
  const data::Manifest full = data::read_manifest((synth_set() / "manifest.jsonl").string());
  data::Manifest m = full.select("train");
  ASSERT_GE(m.rows.size(), 8u);
  m.rows.resize(6);  // two groups of 3 rows, as a sampler hands them over
  const fs::path d = fresh_dir("unreadable");
  write_text(d / "corrupt.png", "not a png at all");
  m.rows[1].image = (d / "missing.png").string();
  m.rows[3].image = (d / "corrupt.png").string();
  const std::vector<size_t> rows = {0, 1, 2, 3, 4, 5};
  data::LoadOptions lo;
  lo.size = 32;
  lo.group = 3;
  EXPECT_THROW(data::load_batch(m, rows, test_model(), lo), InputError);
  std::vector<std::string> skipped;
  const data::Batch b = data::load_batch(m, rows, test_model(), lo, &skipped);
  ASSERT_EQ(b.images.size(), 6u);
  ASSERT_EQ(skipped.size(), 2u);
  EXPECT_NE(skipped[0].find("missing.png"), std::string::npos) << skipped[0];
  EXPECT_NE(skipped[1].find("corrupt.png"), std::string::npos) << skipped[1];
  EXPECT_EQ(b.images[1].pixels, b.images[2].pixels) << "row 1 takes the next readable row of its group";
  EXPECT_EQ(b.images[3].pixels, b.images[4].pixels) << "row 3 takes row 4, not a row of the other group";
  EXPECT_NE(b.images[0].pixels, b.images[2].pixels);
  // A group with nothing readable cannot be filled.
  m.rows[4].image = m.rows[5].image = (d / "missing.png").string();
  skipped.clear();
  EXPECT_THROW(data::load_batch(m, rows, test_model(), lo, &skipped), InputError);
}

// Configs: each bad key is named; nothing else is needed to see the error.
TEST(TrainConfig, ErrorsNameTheKey) {
  const fs::path d = fresh_dir("config");
  write_text(d / "m.jsonl", "{\"image\": \"a.png\"}\n");
  const std::string good =
      "model: x.h5\nnetwork: {arch: tiny, size: 32}\ndata: {train: m.jsonl}\nbatch: 3\n"
      "stages:\n  - {name: one, steps: 5, lr: 1.0e-3, sampling: triplets, group: 3, terms: {img: 1, lmk: 0.03, id: "
      "0.01}}\n";
  write_text(d / "good.yaml", good);
  const auto c = train::read_config((d / "good.yaml").string());
  EXPECT_EQ(c.stages.size(), 1u);
  EXPECT_EQ(c.stages[0].weights[objective::Term::Identity], 0.01f);
  EXPECT_EQ(c.model, (d / "x.h5").string());
  auto expect_error = [&](const std::string& text, const std::string& key) {
    write_text(d / "bad.yaml", text);
    try {
      train::read_config((d / "bad.yaml").string());
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what(); }
  };
  expect_error(good + "learning_rate: 3\n", "'learning_rate'");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, terms: {img: -1}}\n", "stages[0].terms.img");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, terms: {imag: 1}}\n", "stages[0].terms.imag");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, terms: {img: 1, temporal: 0.1}}\n",
               "stages[0].terms.temporal");
  expect_error("data: {train: nothere.jsonl}\nstages:\n  - {steps: 5, terms: {img: 1}}\n", "nothere.jsonl");
  expect_error("data: {train: m.jsonl}\nbatch: 4\nstages:\n  - {steps: 5, sampling: triplets, terms: {id: 1}}\n",
               "group");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, terms: {id: 1}}\n", "triplets");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, sampling: mixed, terms: {img: 1}}\n", "mix");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, mix: {a: 1}, terms: {img: 1}}\n", "mix");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, sampling: mixed, mix: {a: -1}, terms: {img: 1}}\n",
               "stages[0].mix.a");
  {
    write_text(d / "mixed.yaml",
               "data: {train: m.jsonl}\nbatch: 6\nstages:\n  - {steps: 5, sampling: mixed, group: 3, mix: {celeba: 1, "
               "bp4d: 2}, terms: {img: 1, id: 1}}\n");
    const auto mc = train::read_config((d / "mixed.yaml").string());
    EXPECT_EQ(mc.stages[0].mix.at("bp4d"), 2.0);
  }
  expect_error("data: {train: m.jsonl}\nnetwork: {size: 8}\nstages:\n  - {steps: 5, terms: {img: 1}}\n",
               "network.size");
  expect_error("data: [1, 2]\n", "'data'");
  // Found by fuzz_config (each ended in std::terminate): a list as a key, a manifest path too
  // long for the system, a value of the wrong YAML kind.
  expect_error("network:\n  ? [a, b]\n  : 1\n", "'network' has a key that is not a plain name");
  expect_error("data: {train: " + std::string(5000, 'x') + "}\nstages:\n  - {steps: 5, terms: {img: 1}}\n",
               "does not exist");
  expect_error("data: {train: m.jsonl}\nstages:\n  - {steps: 5, terms: [1]}\n", "stages[0].terms");
}

}  // namespace
}  // namespace auface::test
