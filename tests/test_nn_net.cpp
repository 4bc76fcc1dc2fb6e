// ResNets end to end on lavapipe: torchvision names and sizes, memory plan, whole-network
// gradient, overfitting a batch, AdamW (reference, clipping, NaN guard), safetensors and
// checkpoints, the face head.
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "model_fixtures.h"
#include "nn/checkpoint.h"
#include "nn/resnet.h"
#include "nn/train_step.h"
#include "objective/head.h"
#include "render/face_renderer.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=NnNetTest.*): VkTest fails any validation message.
class NnNetTest : public VkTest {};

namespace fs = std::filesystem;

int64_t numel_sum(const nn::ResNet& net) {
  int64_t n = 0;
  for (const auto& p : net.params()) n += shape_numel(p.shape);
  return n;
}

const nn::ParamInfo* find(const nn::ResNet& net, const std::string& name) {
  for (const auto& p : net.params())
    if (p.name == name) return &p;
  return nullptr;
}

fs::path temp_dir(const char* name) {
  fs::path d = fs::temp_directory_path() / ("auface_nn_" + std::string(name) + "_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

TEST_F(NnNetTest, ResNetLayoutMatchesTorchvision) {
  nn::ResNet r18(ctx(), nn::resnet_config("resnet18", 1000), 1, 224, 224, true);
  EXPECT_EQ(numel_sum(r18), 11689512);  // torchvision.models.resnet18().parameters()
  nn::ResNet r50(ctx(), nn::resnet_config("resnet50", 1000), 1, 224, 224, true);
  EXPECT_EQ(numel_sum(r50), 25557032);
  const std::pair<const char*, Shape> expect18[] = {{"conv1.weight", {64, 3, 7, 7}},
                                                    {"bn1.weight", {64}},
                                                    {"layer1.0.conv1.weight", {64, 64, 3, 3}},
                                                    {"layer2.0.downsample.0.weight", {128, 64, 1, 1}},
                                                    {"layer2.0.downsample.1.bias", {128}},
                                                    {"layer4.1.bn2.weight", {512}},
                                                    {"fc.weight", {1000, 512}},
                                                    {"fc.bias", {1000}}};
  for (const auto& [name, shape] : expect18) {
    const auto* p = find(r18, name);
    ASSERT_NE(p, nullptr) << name;
    EXPECT_EQ(p->shape, shape) << name;
  }
  const auto* p = find(r50, "layer3.5.conv3.weight");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->shape, (Shape{1024, 256, 1, 1}));
  EXPECT_EQ(r50.params().size(), 161u);  // 53 convs + 53 x 2 norm affines + fc weight, bias
  EXPECT_THROW(nn::resnet_config("resnet19", 10), InputError);
  // Weight decay covers the convolution and fc weights only, which come first.
  for (const auto& q : r18.params()) EXPECT_EQ(q.decay, q.offset < r18.decay_end()) << q.name;
}

TEST_F(NnNetTest, MemoryPlanSharesTheArenaAndIsKnownBeforeRunning) {
  nn::ResNet r50(ctx(), nn::resnet_config("resnet50", 257), 30, 224, 224, true);
  const auto& p = r50.plan();
  std::printf("ResNet-50 training step, batch 30, 224x224: %s\n", p.describe().c_str());
  EXPECT_LT(p.arena, p.arena_unshared);
  EXPECT_GE(p.arena, p.activations_saved);  // what backward needs is live at the turn
  EXPECT_EQ(p.gradients, uint64_t(r50.param_count()) * 4);
  // Too large for lavapipe's 2 GiB heap: a clear error with the size, not a crash.
  if (ctx().caps().type == "cpu") {
    try {
      nn::ResNet big(ctx(), nn::resnet_config("resnet50", 257), 30, 224, 224);
      ADD_FAILURE() << "expected an out-of-memory error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("lower the batch size"), std::string::npos) << e.what();
    }
  }
}

struct Batch {
  std::vector<float> images, targets;
};
Batch random_batch(const nn::ResNet& net, uint32_t seed) {
  return Batch{to_f32(randn_f32(size_t(net.input().numel()), seed, 1.0)),
               to_f32(randn_f32(size_t(net.output().numel()), seed + 1, 1.0))};
}
// Uploads the batch's images into the network's input and its targets into the step's.
void upload_batch(const nn::ResNet& net, const nn::RegressionStep& step, const Batch& b) {
  Tensor input = net.input(), targets = step.targets();
  input.upload(b.images);
  targets.upload(b.targets);
}

// The GPU's training-mode forward, loss and backward of a whole (tiny) network against the
// double-precision reference composed from the per-layer references (each of which has its
// own finite-difference test), element by element. extra: values per image appended to the
// pooled features (the regressor's landmark input).
void check_network_gradient(vk::Context& c, nn::NormKind norm, int64_t extra = 0) {
  nn::ResNetConfig cfg = nn::resnet_config("tiny", 5, norm);
  cfg.extra_inputs = extra;
  nn::ResNet net(c, cfg, 3, 32, 32);
  net.init(7);
  Tensor fc = net.param("fc.weight");
  fc.upload(to_f32(randn_f32(size_t(fc.numel()), 8, 0.3)));  // a zero fc would stop the gradient
  const auto images = randn_f32(size_t(net.input().numel()), 9, 1.0),
             targets = randn_f32(size_t(net.output().numel()), 10, 1.0);
  Tensor input = net.input();
  input.upload(to_f32(images));
  std::vector<double> extras;
  if (extra > 0) {
    Tensor fe = net.param("fc_extra.weight");
    ASSERT_EQ(fe.shape(), (Shape{5, extra}));
    fe.upload(to_f32(randn_f32(size_t(fe.numel()), 11, 0.3)));
    extras = randn_f32(size_t(3 * extra), 12, 1.0);
    Tensor e = net.extra_input();
    e.upload(to_f32(extras));
  }
  Tensor t = Tensor::from<float>(c, to_f32(targets), net.output().shape(), "targets");
  Tensor loss = Tensor::empty(c, {1}, DType::f32, "loss");
  vk::Recorder rec(c);
  rec.begin();
  net.record_forward(rec, true);
  nn::mse_loss(rec, net.output(), t, 1.0f, net.output_grad(), loss);
  net.record_backward(rec);
  rec.end();
  rec.run();
  const auto want = net.reference_step(images, targets, extras);
  if (extra > 0) {  // the extra values do reach the output: the reference without them differs
    const auto without = net.reference_step(images, targets, std::vector<double>(extras.size(), 0.0));
    double d = 0;
    for (size_t i = 0; i < without.output.size(); ++i) d = std::max(d, std::abs(without.output[i] - want.output[i]));
    EXPECT_GT(d, 0.1);
  }
  EXPECT_NEAR(loss.download<float>()[0], want.loss, 1e-4 * want.loss);
  expect_close(net.output().download<float>(), want.output, 1e-4, "output");
  const auto g = net.grads().download<float>();
  for (const auto& p : net.params()) {
    const int64_t n = shape_numel(p.shape);
    expect_close(std::vector<float>(g.begin() + p.offset, g.begin() + p.offset + n),
                 std::vector<double>(want.grads.begin() + p.offset, want.grads.begin() + p.offset + n), 2e-3,
                 p.name.c_str());
  }
}

TEST_F(NnNetTest, ResNetGradientMatchesDoubleReference) { check_network_gradient(ctx(), nn::NormKind::Batch); }
TEST_F(NnNetTest, ResNetGradientMatchesDoubleReferenceGroupNorm) { check_network_gradient(ctx(), nn::NormKind::Group); }
TEST_F(NnNetTest, ResNetWithExtraInputsGradientMatchesDoubleReference) {
  check_network_gradient(ctx(), nn::NormKind::Group, 6);
}

TEST_F(NnNetTest, TinyResNetOverfitsFourImages) {
  nn::ResNet net(ctx(), nn::resnet_config("tiny", 8), 4, 32, 32);
  net.init(1);
  nn::AdamW opt(ctx(), net.param_count(), net.decay_end(), nn::AdamWOptions{3e-3f, 0.9f, 0.999f, 1e-8f, 1e-4f, 10.0f});
  nn::RegressionStep step(ctx(), net, opt);
  upload_batch(net, step, random_batch(net, 2));
  const auto t0 = std::chrono::steady_clock::now();
  const float first = step.run();
  float last = first;
  int steps = 1;
  while (steps < 400 && last > first / 150) last = step.run(), ++steps;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("tiny ResNet, 4 images 32x32 -> 8 targets: loss %.4g -> %.4g in %d steps, %.1f s\n", first, last, steps,
              secs);
  EXPECT_LT(last, first / 100);
  EXPECT_EQ(opt.status().step, uint32_t(steps));
  EXPECT_EQ(net.batches_tracked, steps);
}

TEST_F(NnNetTest, TrainingIsDeterministicAndCheckpointsResumeBitExactly) {
  const fs::path dir = temp_dir("ckpt");
  const std::string ck = (dir / "step5.safetensors").string();
  const nn::AdamWOptions o{1e-3f, 0.9f, 0.999f, 1e-8f, 1e-2f, 1.0f};
  std::vector<float> reference;
  {
    nn::ResNet net(ctx(), nn::resnet_config("tiny", 6), 2, 32, 32);
    net.init(3);
    nn::AdamW opt(ctx(), net.param_count(), net.decay_end(), o);
    nn::RegressionStep step(ctx(), net, opt);
    upload_batch(net, step, random_batch(net, 4));
    for (int i = 0; i < 5; ++i) step.run();
    nn::save_checkpoint(ck, net, &opt);
    for (int i = 0; i < 5; ++i) step.run();
    reference = net.weights().download<float>();
  }
  {  // the same ten steps again: bit-identical
    nn::ResNet net(ctx(), nn::resnet_config("tiny", 6), 2, 32, 32);
    net.init(3);
    nn::AdamW opt(ctx(), net.param_count(), net.decay_end(), o);
    nn::RegressionStep step(ctx(), net, opt);
    upload_batch(net, step, random_batch(net, 4));
    for (int i = 0; i < 10; ++i) step.run();
    const auto again = net.weights().download<float>();
    EXPECT_EQ(std::memcmp(again.data(), reference.data(), again.size() * 4), 0) << "two runs differ";
  }
  {  // resume from step 5 in fresh objects: the last five steps reproduce exactly
    nn::ResNet net(ctx(), nn::resnet_config("tiny", 6), 2, 32, 32);
    net.init(99);
    nn::AdamW opt(ctx(), net.param_count(), net.decay_end(), o);
    nn::load_checkpoint(ck, net, &opt);
    EXPECT_EQ(opt.status().step, 5u);
    EXPECT_EQ(net.batches_tracked, 5);
    // The state dict round-trips bit-exactly.
    const auto st = net.state_dict();
    const auto back = io::read_safetensors(ck);
    for (const auto& [name, t] : st.tensors) {
      ASSERT_TRUE(back.has(name)) << name;
      EXPECT_EQ(back.tensors.at(name).data, t.data) << name;
    }
    nn::RegressionStep step(ctx(), net, opt);
    upload_batch(net, step, random_batch(net, 4));
    for (int i = 0; i < 5; ++i) step.run();
    const auto resumed = net.weights().download<float>();
    EXPECT_EQ(std::memcmp(resumed.data(), reference.data(), resumed.size() * 4), 0) << "resumed training differs";
  }
  fs::remove_all(dir);
}

TEST_F(NnNetTest, NonFiniteGradientSkipsTheStepAndTouchesNothing) {
  nn::ResNet net(ctx(), nn::resnet_config("tiny", 4), 2, 32, 32);
  net.init(5);
  nn::AdamW opt(ctx(), net.param_count(), net.decay_end(), nn::AdamWOptions{});
  nn::RegressionStep step(ctx(), net, opt);
  const Batch b = random_batch(net, 6);
  upload_batch(net, step, b);
  Tensor input = net.input();
  step.run();
  const auto w = net.weights().download<float>(), m = opt.m().download<float>();
  const auto stats = net.state_dict();
  auto bad = b.images;
  bad[17] = std::nanf("");
  input.upload(bad);
  const float loss = step.run();
  EXPECT_TRUE(std::isnan(loss));
  const auto s = opt.status();
  EXPECT_FALSE(s.last_ok);
  EXPECT_EQ(s.skipped, 1u);
  EXPECT_EQ(s.step, 1u);
  EXPECT_EQ(net.batches_tracked, 1);
  const auto w2 = net.weights().download<float>(), m2 = opt.m().download<float>();
  EXPECT_EQ(std::memcmp(w.data(), w2.data(), w.size() * 4), 0) << "weights changed on a skipped step";
  EXPECT_EQ(std::memcmp(m.data(), m2.data(), m.size() * 4), 0) << "moments changed on a skipped step";
  const auto stats2 = net.state_dict();
  for (const auto& [name, t] : stats.tensors) EXPECT_EQ(stats2.tensors.at(name).data, t.data) << name;
  input.upload(b.images);
  EXPECT_TRUE(std::isfinite(step.run()));
  EXPECT_EQ(opt.status().step, 2u);
}

// AdamW with clipping against a double reference on random data.
TEST_F(NnNetTest, AdamWMatchesReferenceWithClippingAndDecayRange) {
  const int64_t n = 10000, decay_end = 6000;
  const auto p0 = randn_f32(n, 30, 1.0), g0 = randn_f32(n, 31, 1.0);
  const nn::AdamWOptions o{1e-2f, 0.9f, 0.99f, 1e-8f, 0.1f, 5.0f};
  nn::AdamW opt(ctx(), n, decay_end, o);
  Tensor p = Tensor::from<float>(ctx(), to_f32(p0), {n}, "p"), g = Tensor::from<float>(ctx(), to_f32(g0), {n}, "g");
  vk::Recorder rec(ctx());
  rec.begin();
  opt.record(rec, p, g);
  rec.end();
  std::vector<double> P = p0, M(n, 0.0), V(n, 0.0);
  double norm = 0;
  for (double x : g0) norm += x * x;
  norm = std::sqrt(norm);
  const double scale = std::min(1.0, 5.0 / (norm + 1e-6));
  for (int t = 1; t <= 3; ++t) {
    rec.run();
    for (int64_t i = 0; i < n; ++i) {
      const double gi = g0[i] * scale;
      M[i] = 0.9 * M[i] + 0.1 * gi;
      V[i] = 0.99 * V[i] + 0.01 * gi * gi;
      const double mh = M[i] / (1 - std::pow(0.9, t)), vh = V[i] / (1 - std::pow(0.99, t));
      P[i] -= 1e-2 * (mh / (std::sqrt(vh) + 1e-8) + (i < decay_end ? 0.1 : 0.0) * P[i]);
    }
  }
  expect_close(p.download<float>(), P, 1e-5, "params");
  const auto s = opt.status();
  EXPECT_EQ(s.step, 3u);
  EXPECT_EQ(s.clipped, 3u);
  EXPECT_NEAR(s.grad_norm, norm, 1e-4 * norm);
}

TEST_F(NnNetTest, SafetensorsFormatAndCheckpointErrors) {
  const fs::path dir = temp_dir("st");
  io::SafeTensors st;
  st.tensors["b"] = io::st_f32({1, 2, 3, 4, 5, 6}, {2, 3});
  st.tensors["a"] = io::st_i64(42);
  st.metadata["note"] = "x";
  const std::string f = (dir / "t.safetensors").string();
  io::write_safetensors(f, st);
  {  // the bytes follow the format: u64 header length, JSON, data in name order
    std::ifstream in(f, std::ios::binary);
    uint64_t n = 0;
    in.read(reinterpret_cast<char*>(&n), 8);
    std::string h(n, '\0');
    in.read(h.data(), std::streamsize(n));
    const auto j = nlohmann::json::parse(h);
    EXPECT_EQ(j["b"]["dtype"], "F32");
    EXPECT_EQ(j["b"]["shape"], nlohmann::json::array({2, 3}));
    EXPECT_EQ(j["a"]["data_offsets"], nlohmann::json::array({0, 8}));
    EXPECT_EQ(j["b"]["data_offsets"], nlohmann::json::array({8, 32}));
    EXPECT_EQ(j["__metadata__"]["note"], "x");
    EXPECT_EQ(n % 8, 0u);
  }
  const auto back = io::read_safetensors(f);
  EXPECT_EQ(back.f32("b", {2, 3}), (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_THROW(back.f32("b", {3, 2}), InputError);
  EXPECT_THROW(back.f32("c", {1}), InputError);
  // Truncated, garbage, missing: clear errors.
  fs::resize_file(f, fs::file_size(f) - 4);
  EXPECT_THROW(io::read_safetensors(f), InputError);
  { std::ofstream(f, std::ios::binary) << "not a safetensors file at all"; }
  EXPECT_THROW(io::read_safetensors(f), InputError);
  EXPECT_THROW(io::read_safetensors((dir / "missing.safetensors").string()), InputError);
  EXPECT_THROW(io::write_safetensors((dir / "no" / "such" / "dir.safetensors").string(), st), InputError);

  nn::ResNet net(ctx(), nn::resnet_config("tiny", 3), 2, 32, 32);
  const std::string ck = (dir / "net.safetensors").string();
  nn::save_checkpoint(ck, net, nullptr);
  const auto w = net.weights().download<float>();
  auto edit = [&](const std::function<void(io::SafeTensors&)>& change) {
    auto s = io::read_safetensors(ck);
    change(s);
    io::write_safetensors((dir / "edited.safetensors").string(), s);
    return (dir / "edited.safetensors").string();
  };
  auto expect_error = [&](const std::string& file, const char* needle) {
    try {
      nn::load_checkpoint(file, net, nullptr);
      ADD_FAILURE() << "expected an error mentioning " << needle;
    } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what(); }
    const auto w2 = net.weights().download<float>();
    EXPECT_EQ(std::memcmp(w.data(), w2.data(), w.size() * 4), 0) << "a failed load changed the weights";
  };
  expect_error(edit([](io::SafeTensors& s) { s.tensors.erase("layer3.0.conv2.weight"); }), "layer3.0.conv2.weight");
  expect_error(edit([](io::SafeTensors& s) {
                 s.tensors["fc.weight"] = io::st_f32(std::vector<float>(64), {2, 32});
               }),
               "fc.weight");
  expect_error(edit([](io::SafeTensors& s) { s.metadata["arch"] = "resnet50"; }), "resnet50");
  expect_error(edit([](io::SafeTensors& s) { s.tensors["layer5.0.conv1.weight"] = io::st_f32({1}, {1}); }), "layer5");
  // Starting from another head: skip fc.* and keep the network's own.
  auto other = edit([](io::SafeTensors& s) {
    s.tensors["fc.weight"] = io::st_f32(std::vector<float>(1000 * 32), {1000, 32});
    s.tensors["fc.bias"] = io::st_f32(std::vector<float>(1000), {1000});
  });
  EXPECT_NO_THROW(net.load_state_dict(io::read_safetensors(other), {"fc.weight", "fc.bias"}));
  fs::remove_all(dir);
}

TEST_F(NnNetTest, FaceHeadStartsAtTheMeanFaceAndBackpropagates) {
  const auto& m = test_model();
  const int64_t B = 2;
  objective::FaceHead head(ctx(), m, 224, B);
  EXPECT_EQ(head.outputs(),
            6 + m.identity_modes() + m.au_count() * m.expression_shapes() + m.au_count() + m.albedo_modes() + 27);
  const auto base = render::default_params(m, 224);
  const auto raw0 = randn_f32(size_t(B * head.outputs()), 40, 0.5);
  Tensor raw = Tensor::from<float>(ctx(), to_f32(raw0), {B, head.outputs()}, "raw");
  Tensor zero = Tensor::empty(ctx(), {B, head.outputs()}, DType::f32, "zero");
  zero.fill(0.0f);
  Tensor graw = Tensor::empty(ctx(), {B, head.outputs()}, DType::f32, "graw");
  vk::Recorder rec(ctx());
  rec.begin();
  head.record_decode(rec, zero);
  rec.end();
  rec.run();
  EXPECT_EQ(head.group("pose").download<float>()[3], base.pose[3]);
  EXPECT_EQ(head.group("eta").download<float>()[0], base.eta[0]);
  EXPECT_EQ(head.group("gamma").download<float>()[27], base.gamma[0]);  // image 1's first SH value
  // Random raw: GPU decode matches the host's; backward of L = <w, params> matches FD.
  rec.begin();
  head.record_decode(rec, raw);
  rec.end();
  rec.run();
  const auto w = randn_f32(size_t(head.params().numel()), 41, 1.0);
  Tensor dp = head.dparams();
  dp.upload(to_f32(w));
  rec.begin();
  head.record_backward(rec, raw, graw);
  rec.end();
  rec.run();
  const auto got = head.params().download<float>(), g = graw.download<float>();
  const int64_t R = head.outputs();
  int64_t held_low = 0, pushed_in = 0;
  for (int64_t b = 0; b < B; ++b) {
    std::vector<float> row(raw0.begin() + b * R, raw0.begin() + (b + 1) * R);
    const auto want = head.decode_row(row);
    for (const auto& gr : head.groups())
      for (int64_t j = 0; j < gr.width; ++j) {
        const size_t o = size_t(gr.offset + b * gr.width + j), c = size_t(gr.first + j);
        ASSERT_NEAR(got[o], want[c], 1e-5 * (1 + std::abs(want[c]))) << gr.name;
        if (gr.name == "alpha") {
          // The AU intensities are clamped at 0 (AlphaBounds' default): below it the gradient
          // passes only when a descent step moves the intensity back up (the projected gradient).
          ASSERT_GE(got[o], 0.0f);
          const float lin = float(base.alpha[size_t(j)]) + row[c];
          if (lin < 0) {
            ++held_low;
            pushed_in += w[o] < 0;
            ASSERT_EQ(g[size_t(b * R) + c], w[o] > 0 ? 0.0f : float(w[o])) << "alpha column " << j;
            continue;
          }
        }
        auto f = [&](float v) {
          auto r2 = row;
          r2[c] = v;
          return double(head.decode_row(r2)[c]);
        };
        const double h = 1e-2, fd = (f(row[c] + float(h)) - f(row[c] - float(h))) / (2 * h) * w[o];
        if (gr.name == "alpha" && float(base.alpha[size_t(j)]) + row[c] < 2 * h) continue;  // FD across the kink
        ASSERT_NEAR(g[size_t(b * R) + c], fd, 1e-3 * (1 + std::abs(fd))) << gr.name << " column " << j;
      }
  }
  EXPECT_GT(held_low, 0);  // the random rows reach both sides of the bound
  EXPECT_GT(pushed_in, 0);
  // An upper bound too: every decoded intensity in [0.1, 0.3], on the device and on the host.
  objective::FaceHead bounded(ctx(), m, 224, B, {0.1f, 0.3f});
  rec.begin();
  bounded.record_decode(rec, raw);
  rec.end();
  rec.run();
  for (float a : bounded.group("alpha").download<float>()) {
    EXPECT_GE(a, 0.1f);
    EXPECT_LE(a, 0.3f);
  }
  EXPECT_THROW(objective::FaceHead(ctx(), m, 224, B, {1.0f, 0.5f}), InputError);
}

}  // namespace
}  // namespace auface::test
