// The training step (trainer/train/train_step.h): ResNet -> face head -> objective -> backward ->
// AdamW. Its parameter gradient against central differences of the whole loss, and a few
// steps lowering the objective on a tiny network and image.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "model_fixtures.h"
#include "train/train_step.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=TrainStepTest.*): VkTest fails any validation message.
class TrainStepTest : public VkTest {};

using objective::Term;

// B renders of random faces of the test model at size x size, with their landmarks.
data::Batch rendered_batch(vk::Context& ctx, const model::FaceModel& m, int64_t B, int64_t size, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  ops::RasterOptions o;
  o.width = o.height = size;
  render::FaceRenderer r(ctx, m, B, o);
  std::vector<render::FaceParams> faces;
  for (int64_t b = 0; b < B; ++b) {
    render::FaceParams p = render::default_params(m, size);
    for (auto& x : p.beta) x = u(rng);
    for (auto& x : p.alpha) x = 0.5f + 0.4f * u(rng);
    p.pose[1] = 0.3f * u(rng);
    faces.push_back(p);
  }
  r.render(faces);
  data::Batch batch;
  for (int64_t b = 0; b < B; ++b) {
    batch.images.push_back(r.image(b, {0.3f + 0.2f * float(b), 0.4f, 0.5f}));
    batch.landmarks.push_back(r.landmarks_2d(b));
  }
  return batch;
}

objective::LossWeights smooth_terms() {  // the terms without the rasteriser's discontinuities
  objective::LossWeights w;
  w[Term::Landmark] = 1e-2f;
  w[Term::SparseBeta] = 1e-2f;
  w[Term::SparseAlpha] = 1e-2f;
  w[Term::AuCorr] = 0.1f;
  w[Term::Deformation] = 1e-2f;
  return w;
}

// d loss / d weight of the whole step (head, ResNet-tiny with batch norm in training mode,
// the objective) against central differences, at the largest-gradient weights of the first
// convolution, a norm, and the final layer. At 64 x 64 (not 32): at 32 the last stage's batch
// norm sees 2 values per channel (1 x 1 maps, B = 2), a function so curved that central
// differences disagree with the exact derivative by 2x (the network's own double reference
// agrees with the GPU there; measured while writing this test). The AU intensities unbounded
// here: the clamp's projected gradient is by design not its derivative (FaceHeadStartsAtThe...).
TEST_F(TrainStepTest, TrainStepGradientMatchesCentralDifferences) {
  const auto& m = test_model();
  const int64_t B = 2, size = 64;
  const objective::FaceHead probe(ctx(), m, size, B);
  train::FaceTrainStep step(ctx(), m, nn::resnet_config("tiny", probe.outputs()), B, size, nn::AdamWOptions{}, {},
                            vk::Timing::None, objective::AlphaBounds{-1e30f});
  nn::ResNet& net = step.net();
  net.init(7);
  Tensor fc = net.param("fc.weight");  // the zero final layer would stop every gradient
  fc.upload(to_f32(randn_f32(size_t(fc.numel()), 8, 0.02)));
  step.set_batch(rendered_batch(ctx(), m, B, size, 3));
  const auto w = smooth_terms();
  const auto base = step.evaluate(w);
  ASSERT_GT(base.loss, 0.0);
  const auto grads = net.grads().download<float>();
  auto weights = net.weights().download<float>();
  Tensor tw = net.weights();
  int checked = 0;
  for (const char* name : {"conv1.weight", "bn1.weight", "layer1.0.conv2.weight", "fc.weight", "fc.bias"}) {
    const auto it =
        std::find_if(net.params().begin(), net.params().end(), [&](const nn::ParamInfo& p) { return p.name == name; });
    ASSERT_NE(it, net.params().end()) << name;
    const int64_t n = shape_numel(it->shape);
    std::vector<int64_t> idx(static_cast<size_t>(n));
    std::iota(idx.begin(), idx.end(), it->offset);
    std::partial_sort(idx.begin(), idx.begin() + 2, idx.end(),
                      [&](int64_t a, int64_t b) { return std::abs(grads[size_t(a)]) > std::abs(grads[size_t(b)]); });
    for (int k = 0; k < 2; ++k) {
      const size_t i = size_t(idx[size_t(k)]);
      const float w0 = weights[i], h = 2e-3f * std::max(1.0f, std::abs(w0));
      weights[i] = w0 + h;
      tw.upload(weights);
      const double up = step.evaluate(w).loss;
      weights[i] = w0 - h;
      tw.upload(weights);
      const double down = step.evaluate(w).loss;
      weights[i] = w0;
      tw.upload(weights);
      const double fd = (up - down) / (2.0 * double(h)), g = grads[i];
      EXPECT_NEAR(g, fd, 0.05 * std::abs(fd) + 1e-5 * base.loss / double(h))
          << name << " element " << i - size_t(it->offset);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 10);
}

// A few recorded-once steps on one batch lower the objective (image + landmark + L_sp), and
// the step's terms are all reported.
TEST_F(TrainStepTest, TrainStepLowersTheObjective) {
  const auto& m = test_model();
  const int64_t B = 2, size = 32;
  const objective::FaceHead probe(ctx(), m, size, B);
  train::FaceTrainStep step(ctx(), m, nn::resnet_config("tiny", probe.outputs()), B, size,
                            nn::AdamWOptions{3e-3f, 0.9f, 0.999f, 1e-8f, 1e-4f, 10.0f});
  step.net().init(2);
  step.set_batch(rendered_batch(ctx(), m, B, size, 4));
  objective::LossWeights w;
  w[Term::Image] = 1.0f;
  w[Term::Landmark] = 3e-2f;
  w[Term::SparseBeta] = 1e-4f;
  w[Term::SparseAlpha] = 1e-4f;
  w[Term::SparseDelta] = 1e-3f;
  step.record(w);
  const auto first = step.run();
  EXPECT_GT(first.terms[size_t(Term::Image)], 0.0);
  EXPECT_GT(first.terms[size_t(Term::Landmark)], 0.0);
  EXPECT_EQ(first.terms[size_t(Term::AuCorr)], 0.0);
  train::StepResult last = first;
  for (int i = 0; i < 40; ++i) last = step.run();
  EXPECT_EQ(last.optim.step, 41u);
  EXPECT_EQ(step.net().batches_tracked, 41);
  std::printf("train step: loss %.4f -> %.4f in 41 steps (landmark %.4f -> %.4f)\n", first.loss, last.loss,
              first.terms[size_t(Term::Landmark)], last.terms[size_t(Term::Landmark)]);
  EXPECT_LT(last.loss, 0.7 * first.loss);
}

// The head's AU intensities stay in the configured range by construction: a tiny network trained
// a few steps (the AU label term pulling some intensities up, L_sp pulling all down), then run
// on images of random pixels, decodes every intensity inside [0.05, 0.6].
TEST_F(TrainStepTest, TrainedHeadKeepsTheAuIntensitiesInTheirRange) {
  const auto& m = test_model();
  const int64_t B = 2, size = 32;
  const objective::AlphaBounds range{0.05f, 0.6f};
  const objective::FaceHead probe(ctx(), m, size, B);
  train::FaceTrainStep step(ctx(), m, nn::resnet_config("tiny", probe.outputs()), B, size,
                            nn::AdamWOptions{1e-3f, 0.9f, 0.999f, 1e-8f, 1e-4f, 10.0f}, {}, vk::Timing::None, range);
  step.net().init(5);
  Tensor fc = step.net().param("fc.weight");  // a non-zero last layer: intensities on both sides of the range
  fc.upload(to_f32(randn_f32(size_t(fc.numel()), 6, 0.01)));
  data::Batch batch = rendered_batch(ctx(), m, B, size, 7);
  batch.au_labels.assign(size_t(B), std::vector<float>(size_t(m.au_count()), 0.0f));
  batch.au_labels[0][0] = batch.au_labels[1][1] = 1.0f;
  step.set_batch(batch);
  objective::LossWeights w;
  w[Term::Image] = 1.0f;
  w[Term::AuLabel] = 1.0f;
  w[Term::SparseAlpha] = 1e-2f;
  step.record(w);
  for (int i = 0; i < 5; ++i) step.run();
  int64_t at_lower = 0, at_upper = 0, inside = 0;
  for (uint32_t seed = 0; seed < 4; ++seed) {
    data::Batch noise = batch;
    for (size_t b = 0; b < noise.images.size(); ++b) {
      const auto px = randn_f32(noise.images[b].pixels.size(), 100 + seed * 10 + uint32_t(b), 1.0);
      for (size_t i = 0; i < px.size(); ++i) noise.images[b].pixels[i] = float(std::clamp(0.5 + 0.5 * px[i], 0.0, 1.0));
    }
    step.set_batch(noise);
    step.predict(w);
    for (float a : step.head().group("alpha").download<float>()) {
      ASSERT_GE(a, range.lower);
      ASSERT_LE(a, range.upper);
      at_lower += a == range.lower, at_upper += a == range.upper, inside += a > range.lower && a < range.upper;
    }
  }
  std::printf("AU intensities over 4 random batches: %lld at 0.05, %lld at 0.6, %lld inside\n", (long long)at_lower,
              (long long)at_upper, (long long)inside);
  EXPECT_GT(at_lower + at_upper, 0) << "the random last layer reaches a bound";
  EXPECT_GT(inside, 0) << "and decodes intensities between the bounds";
}

}  // namespace
}  // namespace auface::test
