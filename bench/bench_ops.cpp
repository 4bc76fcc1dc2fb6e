// The differentiable ops on a face model, forward and backward, with each op's floor from
// bytes moved and flops against this device's measured ceilings (copy_vec4 bandwidth,
// fma_peak arithmetic) and the ratio measured / floor.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>

#include <map>
#include "fit/fitter.h"
#include "fit/sequence.h"
#include "harness.h"
#include "model/device_model.h"
#include "model/import.h"
#include "ops/assemble.h"
#include "ops/elementwise.h"
#include "ops/losses.h"
#include "ops/normals.h"
#include "ops/project.h"
#include "ops/shade.h"
#include "tensor.h"
#include "train/train_step.h"

namespace auface::bench {

namespace {

// The ceilings measured in this run (or measured here once if their benchmarks were filtered out).
struct Ceilings {
  double bytes_per_ns = 0, flops_per_ns = 0;
};
Ceilings& ceilings(vk::Context& ctx, const Config& cfg) {
  static Ceilings c;
  if (c.bytes_per_ns > 0) return c;
  for (const auto& b : benchmarks()) {
    if (b.name != "copy_vec4" && b.name != "fma_peak") continue;
    Config quick = cfg;
    quick.reps = std::max(3, cfg.reps / 2);
    for (const Result& r : b.run(ctx, quick)) {
      if (r.kernel == "copy_vec4") c.bytes_per_ns = r.metric_value;
      if (r.kernel == "fma_peak") c.flops_per_ns = r.metric_value;
    }
  }
  return c;
}

void add_floor(Result& r, const Ceilings& c, double bytes, double flops) {
  const double floor_ns = std::max(bytes / c.bytes_per_ns, flops / c.flops_per_ns);
  r.sizes["floor_bytes"] = bytes;
  r.sizes["floor_flops"] = flops;
  r.sizes["floor_us"] = floor_ns / 1e3;
  r.sizes["ratio_to_floor"] = r.gpu_ns.median / floor_ns;
  r.metric = "x floor";
  r.metric_value = r.gpu_ns.median / floor_ns;
}

const model::FaceModel& bench_model() {
  static const model::FaceModel m = [] {
    const char* path = std::getenv("AUFACE_BENCH_MODEL");
    return path && *path ? model::load_model(path) : model::make_test_model();
  }();
  return m;
}

std::vector<Result> assemble_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const auto dm = model::upload_model(ctx, fm);
  const Ceilings c = ceilings(ctx, cfg);
  std::vector<Result> out;
  for (int64_t B : cfg.batches_or({2}, {8, 30})) {
    const int64_t V = dm.V, N = dm.N, M = dm.M, K = dm.K;
    Tensor beta = Tensor::from<float>(ctx, normal_floats(B * N, 1, 1.0f), {B, N}, "beta");
    Tensor eta = Tensor::from<float>(ctx, normal_floats(B * K * M, 2, 0.3f), {B, K, M}, "eta");
    Tensor alpha = Tensor::from<float>(ctx, normal_floats(B * K, 3, 0.5f), {B, K}, "alpha");
    Tensor S = Tensor::empty(ctx, {B, V, 3}, DType::f32, "S");
    Tensor gS = Tensor::from<float>(ctx, normal_floats(B * V * 3, 4, 1.0f), {B, V, 3}, "gS");
    Tensor gbeta = Tensor::empty(ctx, {B, N}, DType::f32, "gbeta"),
           geta = Tensor::empty(ctx, {B, K, M}, DType::f32, "geta");
    Tensor galpha = Tensor::empty(ctx, {B, K}, DType::f32, "galpha");
    const auto scratch = ops::make_assemble_scratch(ctx, ops::assemble_dims(dm, beta));
    const nlohmann::json sizes = {{"model", fm.name.substr(0, 24)}, {"B", B}, {"V", V}, {"N", N}, {"M", M}, {"K", K}};
    const double basis_bytes = 4.0 * ((N + M) * 3 * V + K * V);
    {
      vk::Recorder rec(ctx, timed("assemble"));
      rec.begin();
      ops::assemble_forward(rec, dm, beta, eta, alpha, S);
      rec.end();
      Result r = time_recording(rec, cfg, "assemble/forward", sizes, "", 0);
      add_floor(r, c, basis_bytes + 4.0 * B * 3 * V, double(B) * V * (6 * N + M * (2 * K + 6)));
      r.check = "verified against the double reference by the test suite (AssembleMatchesReference*)";
      out.push_back(r);
    }
    {
      vk::Recorder rec(ctx, timed("assemble_bwd"));
      rec.begin();
      ops::assemble_backward(rec, dm, eta, alpha, gS, gbeta, geta, galpha, scratch);
      rec.end();
      Result r = time_recording(rec, cfg, "assemble/backward", sizes, "", 0);
      add_floor(r, c, basis_bytes + 4.0 * B * 3 * V, double(B) * V * (6 * N + 6 * M + 2 * K * M));
      r.check = "verified against the double reference by the test suite";
      out.push_back(r);
    }
  }
  return out;
}

std::vector<Result> project_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const Ceilings c = ceilings(ctx, cfg);
  const ops::Center center = ops::model_center(fm.mean, fm.landmarks);
  std::vector<Result> out;
  for (int64_t B : cfg.batches_or({2}, {8, 30})) {
    const int64_t V = fm.vertices;
    std::vector<float> pose;
    for (int64_t b = 0; b < B; ++b) pose.insert(pose.end(), {0.1f, -0.2f, 0.05f, 9.0f, 112.0f, 112.0f});
    Tensor tp = Tensor::from<float>(ctx, pose, {B, 6}, "pose");
    Tensor S = Tensor::from<float>(ctx, normal_floats(B * V * 3, 5, 5.0f), {B, V, 3}, "S");
    Tensor X = Tensor::empty(ctx, {B, V, 3}, DType::f32, "X");
    Tensor gX = Tensor::from<float>(ctx, normal_floats(B * V * 3, 6, 1.0f), {B, V, 3}, "gX");
    Tensor gS = Tensor::empty(ctx, {B, V, 3}, DType::f32, "gS"), gp = Tensor::empty(ctx, {B, 6}, DType::f32, "gpose");
    Tensor scratch = ops::make_project_scratch(ctx, B, V);
    // Weak perspective (the default) and a pinhole camera (f = 1000 px), which also reads S
    // in the shape gradient.
    for (const bool pinhole : {false, true}) {
      std::vector<float> cam;
      for (int64_t b = 0; b < B; ++b) cam.insert(cam.end(), {pinhole ? 1e-3f : 0.0f, 112.0f, 112.0f});
      Tensor tc = Tensor::from<float>(ctx, cam, {B, ops::kCameraParams}, "camera");
      const nlohmann::json sizes = {{"B", B}, {"V", V}, {"camera", pinhole ? "pinhole" : "weak"}};
      const std::string suffix = pinhole ? "_pinhole" : "";
      {
        vk::Recorder rec(ctx, timed("project"));
        rec.begin();
        ops::project_forward(rec, tp, tc, S, center, X);
        rec.end();
        Result r = time_recording(rec, cfg, "project/forward" + suffix, sizes, "", 0);
        add_floor(r, c, 24.0 * B * V, 30.0 * B * V);
        r.check = "verified against the double reference by the test suite (ProjectMatchesReference*)";
        out.push_back(r);
      }
      {
        vk::Recorder rec(ctx, timed("project_bwd"));
        rec.begin();
        ops::project_backward(rec, tp, tc, S, center, gX, gS, gp, scratch);
        rec.end();
        Result r = time_recording(rec, cfg, "project/backward" + suffix, sizes, "", 0);
        add_floor(r, c, (pinhole ? 48.0 : 36.0) * B * V, 60.0 * B * V);
        r.check = "verified against the double reference by the test suite";
        out.push_back(r);
      }
    }
  }
  return out;
}

// The per-vertex part of a fitting step (assemble -> project -> landmark loss, and normals ->
// albedo + SH shading with a fixed upstream colour gradient, then every backward) as one
// recording, beside the same math in PyTorch on the CPU when --torch is given
// (bench/torch_ops.py, Debian's python3-torch).
std::vector<Result> chain_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const auto dm = model::upload_model(ctx, fm);
  const ops::Center center = ops::model_center(fm.mean, fm.landmarks);
  std::vector<Result> out;
  for (int64_t B : cfg.batches_or({2}, {8, 30})) {
    const int64_t V = dm.V, N = dm.N, M = dm.M, K = dm.K;
    auto f32 = [&](Shape sh, const char* n) { return Tensor::empty(ctx, std::move(sh), DType::f32, n); };
    Tensor beta = Tensor::from<float>(ctx, normal_floats(B * N, 1, 1.0f), {B, N}, "beta");
    Tensor eta = Tensor::from<float>(ctx, normal_floats(B * K * M, 2, 0.3f), {B, K, M}, "eta");
    Tensor alpha = Tensor::from<float>(ctx, normal_floats(B * K, 3, 0.5f), {B, K}, "alpha");
    std::vector<float> pose;
    for (int64_t b = 0; b < B; ++b) pose.insert(pose.end(), {0.1f, -0.2f, 0.05f, 9.0f, 112.0f, 112.0f});
    Tensor tp = Tensor::from<float>(ctx, pose, {B, 6}, "pose"), cam = f32({B, ops::kCameraParams}, "camera");
    cam.fill(0.0f);  // weak perspective
    Tensor S = f32({B, V, 3}, "S"), X = f32({B, V, 3}, "X"), gX = f32({B, V, 3}, "gX"), gS = f32({B, V, 3}, "gS");
    Tensor gb = f32({B, N}, "gbeta"), ge = f32({B, K, M}, "geta"), ga = f32({B, K}, "galpha"),
           gp = f32({B, 6}, "gpose");
    Tensor target = Tensor::from<float>(ctx, uniform_floats(B * 68 * 2, 4, 60, 160), {B, 68, 2}, "target");
    Tensor lmi = Tensor::from<uint32_t>(ctx, fm.landmarks, {68}, "landmarks");
    Tensor lmw = Tensor::from<float>(ctx, std::vector<float>(68, 1.0f), {68}, "weights");
    Tensor il = f32({B}, "img loss"), loss = f32({1}, "loss"), ps = ops::make_project_scratch(ctx, B, V);
    const auto as = ops::make_assemble_scratch(ctx, ops::assemble_dims(dm, beta));
    const int64_t A = dm.A;
    const auto topo = ops::make_vertex_triangles(ctx, fm.triangles, V);
    Tensor delta = Tensor::from<float>(ctx, normal_floats(B * A, 5, 0.5f), {B, A}, "delta");
    std::vector<float> light;
    for (int64_t i = 0; i < B * 3; ++i)
      for (int k = 0; k < 9; ++k) light.push_back(k == 0 ? 1.0f : 0.1f * float((k * 7 + i) % 5) - 0.2f);
    Tensor gamma = Tensor::from<float>(ctx, light, {B, 3, 9}, "gamma");
    Tensor Nrm = f32({B, V, 3}, "normals"), C = f32({B, V, 3}, "colors"), gN = f32({B, V, 3}, "gN");
    Tensor gXs = f32({B, V, 3}, "gX shading");
    const auto nsc = ops::make_normals_scratch(ctx, B, topo);
    const Tensor faces = ops::make_face_normals(ctx, B, topo);
    Tensor gdelta = f32({B, A}, "gdelta"), ggamma = f32({B, 3, 9}, "ggamma");
    Tensor gC = Tensor::from<float>(ctx, normal_floats(B * V * 3, 6, 1e-3f), {B, V, 3}, "gC");
    const auto ss = ops::make_shade_scratch(ctx, B, V, A);
    vk::Recorder rec(ctx, timed("chain"));
    rec.begin();
    rec.fill(gX, 0);
    ops::assemble_forward(rec, dm, beta, eta, alpha, S);
    ops::project_forward(rec, tp, cam, S, center, X);
    ops::landmark_loss(rec, X, lmi, target, lmw, 1.0f, gX, il, loss);
    ops::normals_forward(rec, topo, X, faces, Nrm, ops::NormalFrame::CameraFromImage);
    const ops::ShadeInputs in{dm.albedo_mean, dm.albedo_basis, delta, gamma, Nrm};
    ops::shade_forward(rec, in, C);
    ops::shade_backward(rec, in, gC, {gdelta, ggamma, gN}, ss);
    ops::normals_backward(rec, topo, X, faces, gN, gXs, nsc, ops::NormalFrame::CameraFromImage);
    ops::axpy(rec, 1.0f, gXs, gX);
    ops::project_backward(rec, tp, cam, S, center, gX, gS, gp, ps);
    ops::assemble_backward(rec, dm, eta, alpha, gS, gb, ge, ga, as);
    rec.end();
    Result r = time_recording(rec, cfg, "chain/landmark+shading step",
                              {{"B", B}, {"V", V}, {"N", N}, {"M", M}, {"K", K}, {"A", A}}, "ms", 0);
    r.metric_value = r.gpu_ns.median / 1e6;
    r.check = "each op verified against its double reference by the test suite";
    out.push_back(r);
    const char* model_path = std::getenv("AUFACE_BENCH_MODEL");
    if (torch_requested() && model_path && *model_path) {
      const auto j = run_python_peer("torch_ops.py",
                                     "--model '" + std::string(model_path) + "' --batch " + std::to_string(B) +
                                         " --reps " + std::to_string(cfg.reps),
                                     "python3-torch python3-h5py");
      Result t;
      t.kernel = "torch/landmark+shading step (CPU)";
      t.sizes = {{"B", B}, {"torch", j["config"]["torch"]}, {"threads", j["config"]["threads"]}};
      t.wall_ns = Stats{j["wall_ns"]["median"], j["wall_ns"]["min"], j["wall_ns"]["max"]};
      t.gpu_ns = t.wall_ns;
      t.metric = "x auface";
      t.metric_value = t.wall_ns.median / r.gpu_ns.median;
      t.verified = true;
      t.check = "same math in PyTorch autograd (bench/torch_ops.py); ratio = torch wall / auface GPU time";
      out.push_back(t);
    }
  }
  return out;
}

// Bytes moved and flops of each operation of the fitting step (its floor against the device's
// measured copy bandwidth and fma rate), from the sizes: B images, V vertices, T triangles,
// N/M/K/A identity/expression/AU/albedo modes, P pixels per image, 68 landmarks. Counted: every
// tensor the op must read or write once; flops of the arithmetic per element. Ops whose
// sizes the step does not expose here (fill, sum, axpy: a few small buffers) have none.
std::optional<std::pair<double, double>> step_op_floor(const std::string& op, const model::FaceModel& m, int64_t B,
                                                       int64_t P) {
  const double b = double(B), V = double(m.vertices), T = double(m.triangle_count()), N = double(m.identity_modes()),
               M = double(m.expression_shapes()), K = double(m.au_count()), A = double(m.albedo_modes()),
               px = double(P), L = 68;
  const double basis = 4 * ((N + M) * 3 * V + K * V), vert = 12 * b * V, topo = 4 * (3 * T + V + 1 + 3 * T);
  const double params = b * (6 + N + K + K * M + A + 27);
  // The albedo basis as the device holds it: per-channel copies of scalar fields are stored as
  // the A / 3 fields (model::channel_shared_fields), 2 flops per field, channel and vertex.
  const bool fields = !model::channel_shared_fields(m.albedo_basis, m.albedo_modes(), m.vertices).empty();
  const double albedo_bytes = 4 * (fields ? A / 3 : 3 * A) * V, albedo_flops = fields ? 2 * A : 6 * A;
  if (op == "assemble") return std::pair{basis + 4 * b * (N + K * M + K) + vert, b * V * (6 * N + M * (2 * K + 6))};
  if (op == "assemble_bwd")
    return std::pair{basis + vert + 4 * b * (N + K * M + K), b * V * (6 * N + 6 * M + 2 * K * M)};
  if (op == "project") return std::pair{2 * vert, b * V * 30};
  if (op == "project_bwd") return std::pair{3 * vert, b * V * 60};
  if (op == "normals") return std::pair{2 * vert + topo, b * (45 * T + 10 * V)};
  if (op == "normals_bwd") return std::pair{4 * vert + topo, b * (90 * T + 20 * V)};
  if (op == "shade") return std::pair{albedo_bytes + 12 * V + 2 * vert, b * V * (albedo_flops + 90)};
  if (op == "shade_bwd") return std::pair{albedo_bytes + 12 * V + 4 * vert, b * V * (2 * albedo_flops + 180)};
  if (op == "raster") return std::pair{vert + 12 * T + 24 * b * px, b * (50 * T + 10 * px)};
  if (op == "interpolate") return std::pair{16 * b * px + vert + 12 * b * px, b * px * 20};
  if (op == "interpolate_bwd") return std::pair{28 * b * px + 2 * vert + 48 * b * V, b * px * 60};
  if (op == "photo") return std::pair{56 * b * px, b * px * 15};
  if (op == "landmark_loss") return std::pair{4 * b * L * 5 + 12 * b * L, b * L * 10};
  if (op == "l2_reg") return std::pair{8 * params, 3 * params};
  if (op == "adam") return std::pair{4 * 5 * params, 15 * params};
  return std::nullopt;
}

// A photo to fit: the bench model rendered at size x size, turned 17 degrees (and smiling with
// AU 12 at 0.8 when `smile`), with its landmarks and coverage.
struct FitTarget {
  io::Image photo;
  std::vector<float> landmarks, coverage;
};
FitTarget render_fit_target(vk::Context& ctx, const model::FaceModel& fm, int64_t size, bool smile) {
  ops::RasterOptions ro;
  ro.width = ro.height = size;
  render::FaceRenderer target(ctx, fm, 1, ro);
  render::FaceParams p = render::default_params(fm, size);
  p.pose[1] = 0.3f;
  if (const int au12 = fm.au_index(12); smile && au12 >= 0) p.alpha[size_t(au12)] = 0.8f;
  target.render({p});
  return {smile ? target.image(0, {0.2f, 0.3f, 0.4f}) : target.image(0), target.landmarks_2d(0), target.coverage(0)};
}

// A whole fit as `auface fit` runs it after loading (fitter built, both stages, the final
// render), of a 224 x 224 render of the bench model turned 17 degrees with an AU 12 smile
// (the ICT model: $AUFACE_BENCH_MODEL), median of --reps, with each stage's median. Wall
// time: the fit is many submissions. A fresh process adds model loading and pipeline
// creation (bench/gpu.sh times whole processes).
std::vector<Result> fit_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const int64_t size = cfg.quick ? 64 : 224;
  const FitTarget t = render_fit_target(ctx, fm, size, true);
  fit::FitOptions o;
  if (cfg.quick) o.landmark_steps = o.photo_steps = 20;
  std::vector<double> total, rmse;
  std::map<std::string, std::vector<double>> per_stage;
  std::vector<std::string> order;
  for (int i = 0; i < cfg.warmup + cfg.reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fit::FaceFitter fitter(ctx, fm, {t.photo}, {t.landmarks}, t.coverage);
    const fit::FitReport rep = fitter.fit(o);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (i < cfg.warmup) continue;
    total.push_back(s);
    rmse.push_back(rep.landmark_rmse_px);
    for (const auto& st : rep.stages) {
      const std::string name = st.name + " (" + st.solver + ")";
      if (!per_stage.count(name)) order.push_back(name);
      per_stage[name].push_back(st.seconds);
    }
  }
  const double worst = *std::max_element(rmse.begin(), rmse.end());
  require(cfg.quick || worst < 0.5, "fit: landmark RMSE " + std::to_string(worst) + " px (the test bar is 0.5)");
  auto stats = [](std::vector<double> seconds) {
    for (double& x : seconds) x *= 1e9;
    return stats_of(seconds);
  };
  std::vector<Result> out;
  Result r;
  r.kernel = "fit (both stages, fitter built)";
  r.sizes = {{"size", size}, {"V", fm.vertices}, {"steps", o.landmark_steps + o.photo_steps}};
  r.wall_ns = r.gpu_ns = stats(total);
  r.metric = "s";
  r.metric_value = r.wall_ns.median / 1e9;
  r.verified = true;
  r.check = "landmark RMSE of every timed fit below 0.5 px (worst " + std::to_string(worst) + " px)";
  out.push_back(r);
  for (const auto& name : order) {
    Result st;
    st.kernel = "fit / stage " + name;
    st.sizes = r.sizes;
    st.wall_ns = st.gpu_ns = stats(per_stage[name]);
    st.metric = "s";
    st.metric_value = st.wall_ns.median / 1e9;
    st.verified = true;
    st.check = "part of the fit above";
    out.push_back(st);
  }
  return out;
}

// One full fitting step (render, landmark + photometric losses, every backward, Adam) at
// 224 x 224 for B = 1, 8 and 30 images, with per-operation GPU times from timestamps after every operation
// (on lavapipe those timestamps drain the pipeline, so the per-op sum exceeds the plain step).
std::vector<Result> step_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const int64_t size = cfg.quick ? 64 : 224;
  const FitTarget target = render_fit_target(ctx, fm, size, false);
  const io::Image& photo = target.photo;
  const std::vector<float>&lm = target.landmarks, &cov = target.coverage;
  std::vector<Result> out;
  for (int64_t B : cfg.batches_or({1}, {1, 8, 30})) {
    std::vector<float> mask;
    for (int64_t b = 0; b < B; ++b) mask.insert(mask.end(), cov.begin(), cov.end());
    fit::FaceFitter fitter(ctx, fm, std::vector<io::Image>(size_t(B), photo),
                           std::vector<std::vector<float>>(size_t(B), lm), mask);
    fit::FitOptions o;
    const objective::Stage photo_stage = fit::fit_stages(o)[1];
    fitter.prepare(o, photo_stage);
    {
      vk::Recorder rec(ctx, timed("fit step"));
      rec.begin();
      fitter.record_step(rec, photo_stage, o);
      rec.end();
      Result r = time_recording(rec, cfg, "fit step (photometric stage)",
                                {{"B", B}, {"size", size}, {"V", fm.vertices}}, "ms", 0);
      r.metric_value = r.gpu_ns.median / 1e6;
      r.check = "ops verified by the test suite; the fit itself by FitMeetsTheQualityBarsOnIct";
      out.push_back(r);
    }
    vk::RecorderOptions per;
    per.timing = vk::Timing::PerOp;
    per.name = "fit step per op";
    vk::Recorder rec(ctx, per);
    rec.begin();
    fitter.record_step(rec, photo_stage, o);
    rec.end();
    for (int i = 0; i < cfg.warmup; ++i) rec.run();
    std::map<std::string, std::vector<double>> per_label;
    std::vector<std::string> order;
    for (int i = 0; i < cfg.reps; ++i) {
      rec.run();
      std::map<std::string, double> sum;
      for (const auto& t : rec.timings()) {
        std::string label = t.label.substr(0, t.label.find('/'));
        if (label.rfind("optim", 0) == 0) label = "adam";
        if (!sum.count(label) && per_label.find(label) == per_label.end()) order.push_back(label);
        sum[label] += t.gpu_ns;
      }
      for (auto& [k, v] : sum) per_label[k].push_back(v);
    }
    const Ceilings& ceil = ceilings(ctx, cfg);
    for (const auto& label : order) {
      Result r;
      r.kernel = "fit step / " + label;
      r.sizes = {{"B", B}, {"size", size}};
      r.gpu_ns = r.wall_ns = stats_of(per_label[label]);
      r.metric = "ms";
      r.metric_value = r.gpu_ns.median / 1e6;
      r.verified = true;
      r.check = "per-op timestamps (drain the pipeline on lavapipe)";
      if (const auto f = step_op_floor(label, fm, B, size * size)) {
        add_floor(r, ceil, f->first, f->second);
        char buf[96];
        std::snprintf(buf, sizeof buf, "; %.3f ms", r.gpu_ns.median / 1e6);
        r.check += buf;
      }
      out.push_back(r);
    }
  }
  return out;
}

// One training step of the regressor with stage 1's loss set (img, lmk, G, id on triplets,
// L_sp): network, face head, objective, backward, AdamW. ResNet-18 at 224 (quick: tiny at 64),
// B = 3; and the time split between network, renderer and losses from per-op timestamps.
std::vector<Result> train_step_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const std::string arch = cfg.quick ? "tiny" : "resnet18";
  const int64_t B = 3, size = cfg.quick ? 64 : 224;
  ops::RasterOptions ro;
  ro.width = ro.height = size;
  render::FaceRenderer faces(ctx, fm, B, ro);
  std::vector<render::FaceParams> ps(size_t(B), render::default_params(fm, size));
  for (int64_t b = 0; b < B; ++b) ps[size_t(b)].pose[1] = 0.2f * float(b - 1);
  faces.render(ps);
  data::Batch batch;
  for (int64_t b = 0; b < B; ++b) {
    batch.images.push_back(faces.image(b, {0.3f, 0.4f, 0.5f}));
    batch.landmarks.push_back(faces.landmarks_2d(b));
  }
  objective::LossWeights w;
  for (auto [t, v] : {std::pair{objective::Term::Image, 1.0f},
                      {objective::Term::Landmark, 3e-2f},
                      {objective::Term::Deformation, 1e-2f},
                      {objective::Term::Identity, 1e-2f},
                      {objective::Term::SparseBeta, 1e-4f},
                      {objective::Term::SparseAlpha, 1e-4f},
                      {objective::Term::SparseDelta, 1e-3f}})
    w[t] = v;
  const objective::FaceHead probe(ctx, fm, size, B);
  std::vector<Result> out;
  for (vk::Timing timing : {vk::Timing::Total, vk::Timing::PerOp}) {
    train::FaceTrainStep step(ctx, fm, nn::resnet_config(arch, probe.outputs()), B, size, nn::AdamWOptions{1e-4f}, {},
                              timing);
    step.net().init(1);
    step.set_batch(batch);
    step.record(w);
    const auto first = step.run();
    require(std::isfinite(first.loss) && first.terms[size_t(objective::Term::Image)] > 0 && first.optim.last_ok,
            "train step: the first step's loss is not finite or the step was skipped");
    if (timing == vk::Timing::Total) {
      Result r = time_recording(step.recorder(), cfg, arch + " face training step (stage 1 terms)",
                                {{"B", B}, {"size", size}, {"V", fm.vertices}}, "images/s", 0);
      r.metric_value = double(B) / (r.gpu_ns.median / 1e9);
      r.check = "objective and step gradients verified by the test suite (TrainStepGradientMatchesCentralDifferences)";
      out.push_back(r);
      continue;
    }
    std::map<std::string, double> part;
    double total = 0;
    for (const auto& t : step.recorder().timings()) {
      const std::string& l = t.label;
      const auto starts = [&](const char* p) { return l.rfind(p, 0) == 0; };
      const bool render = starts("assemble") || starts("project") || starts("normals") || starts("shade") ||
                          starts("raster") || starts("interpolate");
      const bool loss = starts("landmark") || starts("photo") || starts("l2") || starts("au_") || starts("dg") ||
                        starts("id_") || starts("reduce") || starts("sum");
      part[render           ? "renderer"
           : loss           ? "losses"
           : starts("head") ? "head"
           : starts("fill") ? "fills"
                            : "network + AdamW"] += t.gpu_ns;
      total += t.gpu_ns;
    }
    for (const auto& [k, v] : part) {
      Result p;
      p.kernel = arch + " face training step/" + k;
      p.sizes = {{"B", B}, {"size", size}};
      p.gpu_ns = p.wall_ns = Stats{v, v, v};
      p.metric = "% of step";
      p.metric_value = 100 * v / std::max(total, 1.0);
      p.verified = true;
      p.check = "one run, timestamp after every op (drains lavapipe: the sum exceeds the plain step)";
      out.push_back(p);
    }
  }
  return out;
}

// A clip as `auface fit` fits a sequence (trainer/fit/sequence.h): 8 frames of the bench model at
// 224 x 224 (the head turning, a smile coming and going), the identity from 4 keyframes, then
// windows of 2 frames warm-started with a third of the photometric steps; against a cold fit
// of one frame (fitter built, both stages). Reported per frame, with the ratio.
std::vector<Result> sequence_bench(vk::Context& ctx, const Config& cfg) {
  const auto& fm = bench_model();
  const int64_t size = cfg.quick ? 64 : 224, n = 8;
  ops::RasterOptions ro;
  ro.width = ro.height = size;
  render::FaceRenderer r(ctx, fm, 1, ro);
  fit::WindowInputs clip;
  for (int64_t f = 0; f < n; ++f) {
    const double t = 2 * 3.14159265358979 * double(f) / double(n);
    render::FaceParams p = render::default_params(fm, size);
    p.pose[1] = float(0.35 * std::sin(t + 1));
    if (const int au12 = fm.au_index(12); au12 >= 0) p.alpha[size_t(au12)] = float(0.8 * std::max(0.0, std::sin(t)));
    r.render({p});
    clip.frames.push_back(size_t(f));
    clip.crops.push_back(r.image(0, {0.2f, 0.3f, 0.4f}));
    clip.landmarks.push_back(r.landmarks_2d(0));
    const auto cov = r.coverage(0);
    clip.masks.insert(clip.masks.end(), cov.begin(), cov.end());
  }
  fit::FitOptions o;
  if (cfg.quick) o.landmark_steps = o.photo_steps = 20;
  fit::SequenceOptions so;
  so.window = 2;
  so.identity_frames = 4;
  const size_t px = size_t(size * size);
  const auto load = [&](const std::vector<size_t>& frames) { return fit::select_frames(clip, frames); };
  double worst = 0;
  const auto done = [&](const fit::WindowInputs&, const fit::FitReport& rep, fit::FaceFitter&) {
    worst = std::max(worst, rep.landmark_rmse_px);
  };
  std::vector<double> cold, identity, per_frame, ratio;
  for (int i = 0; i < cfg.warmup + cfg.reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fit::FaceFitter fitter(ctx, fm, {clip.crops[0]}, {clip.landmarks[0]},
                           std::vector<float>(clip.masks.begin(), clip.masks.begin() + long(px)));
    const fit::FitReport one = fitter.fit(o);
    const double c = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    worst = std::max(worst, one.landmark_rmse_px);
    const fit::SequenceReport seq =
        fit::fit_sequence(ctx, fm, fit::consecutive_windows(size_t(n), so.window), o, so, load, done);
    if (i < cfg.warmup) continue;
    cold.push_back(c * 1e9);
    identity.push_back(seq.identity.seconds * 1e9);
    per_frame.push_back((seq.seconds - seq.identity.seconds) / double(n) * 1e9);
    ratio.push_back(c / ((seq.seconds - seq.identity.seconds) / double(n)));
  }
  require(cfg.quick || worst < 0.5, "sequence: landmark RMSE " + std::to_string(worst) + " px (the test bar is 0.5)");
  const nlohmann::json sizes = {{"size", size},
                                {"V", fm.vertices},
                                {"frames", n},
                                {"window", so.window},
                                {"identity_frames", so.identity_frames}};
  const auto result = [&](const std::string& kernel, const std::vector<double>& ns, const std::string& check) {
    Result x;
    x.kernel = kernel;
    x.sizes = sizes;
    x.wall_ns = x.gpu_ns = stats_of(ns);
    x.metric = "s";
    x.metric_value = x.wall_ns.median / 1e9;
    x.verified = true;
    x.check = check;
    return x;
  };
  const std::string bar = "landmark RMSE of every fit below 0.5 px (worst " + std::to_string(worst) + " px)";
  std::vector<double> sorted = ratio;
  std::sort(sorted.begin(), sorted.end());
  char why[160];
  std::snprintf(why, sizeof why, "%s; a cold fit costs %.1fx a warm frame (median)", bar.c_str(),
                sorted[sorted.size() / 2]);
  return {result("sequence / cold fit of one frame", cold, bar),
          result("sequence / identity pass (4 keyframes)", identity, bar),
          result("sequence / per frame (warm windows of 2)", per_frame, why)};
}

}  // namespace

const std::vector<Benchmark>& op_benchmarks() {
  static const std::vector<Benchmark> all = {
      {"assemble", "shape assembly (Eq. 3, 5, 6) forward/backward; model from $AUFACE_BENCH_MODEL", assemble_bench},
      {"project", "rigid transform + weak perspective (Eq. 11) forward/backward", project_bench},
      {"step", "one full fitting step at 224 x 224 (B = 1, 8, 30), and its per-op GPU times", step_bench},
      {"fit", "a whole fit of one 224 x 224 render (both stages, as auface fit runs them), per-stage split", fit_bench},
      {"sequence", "an 8-frame clip fitted as auface fit fits videos: identity pass, then warm windows; per frame",
       sequence_bench},
      {"train_step",
       "one face training step (ResNet-18 at 224, B = 3, stage 1 terms) and its split network / renderer / losses",
       train_step_bench},
      {"chain", "per-vertex fit step (assemble, project, landmark loss, normals, shading, backward); --torch: PyTorch",
       chain_bench},
  };
  return all;
}

}  // namespace auface::bench
