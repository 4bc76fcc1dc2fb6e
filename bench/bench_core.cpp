// Device ceilings that later kernels are judged against: dispatch cost, bandwidth
// (shader copy, axpy), a deterministic reduction, SGEMM and arithmetic throughput.
#include <cmath>
#include <cstring>
#include <random>

#include "harness.h"
#include "ops/elementwise.h"
#include "ops/gemm.h"
#include "ops/reduce.h"
#include "tensor.h"
#include "vk/kernel.h"

namespace auface::bench {

namespace {

std::vector<Result> dispatch_overhead(vk::Context& ctx, const Config& cfg) {
  const int n = cfg.quick ? 100 : 1000;
  std::vector<Result> out;
  {  // independent empty dispatches: the recorder inserts no barrier
    vk::Recorder rec(ctx, timed("dispatch_overhead"));
    rec.begin();
    for (int i = 0; i < n; ++i) rec.dispatch(ctx.kernel("empty"), {}, vk::Groups{1, 1, 1}, "empty");
    rec.end();
    rec.run();
    require(rec.dispatch_count() == size_t(n) && rec.barrier_count() == 0 && rec.gpu_total_ns() > 0,
            "empty dispatches were not all recorded and timed");
    Result r = time_recording(rec, cfg, "dispatch_overhead/empty", {{"dispatches", n}}, "us/dispatch", 0);
    r.metric_value = r.gpu_ns.median / n / 1e3;
    r.check = "dispatch and barrier counts, GPU time measured";
    out.push_back(r);
  }
  {  // dependent tiny dispatches with a barrier between each
    Tensor x = Tensor::empty(ctx, {256}, DType::f32, "ones");
    Tensor y = Tensor::empty(ctx, {256}, DType::f32, "acc");
    x.fill(1.0f);
    y.fill(0.0f);
    vk::Recorder rec(ctx, timed("dispatch_overhead_dependent"));
    rec.begin();
    for (int i = 0; i < n; ++i) ops::axpy(rec, 1.0f, x, y);
    rec.end();
    rec.run();
    const auto v = y.download<float>();
    require(
        rec.barrier_count() == size_t(n - 1) && std::all_of(v.begin(), v.end(), [&](float f) { return f == float(n); }),
        "dependent axpy chain gave the wrong sum (barriers broken?)");
    Result r = time_recording(rec, cfg, "dispatch_overhead/dependent", {{"dispatches", n}, {"elements", 256}},
                              "us/dispatch", 0);
    r.metric_value = r.gpu_ns.median / n / 1e3;
    r.check = "sum of " + std::to_string(n) + " dependent axpy == " + std::to_string(n);
    out.push_back(r);
  }
  {  // one dispatch per submission: host round trip
    vk::Recorder rec(ctx, timed("submit_latency"));
    rec.begin();
    rec.dispatch(ctx.kernel("empty"), {}, vk::Groups{1, 1, 1}, "empty");
    rec.end();
    rec.run();
    Result r = time_recording(rec, cfg, "submit_latency", {{"dispatches", 1}}, "us/submit (wall)", 0);
    r.metric_value = r.wall_ns.median / 1e3;
    r.check = "submission completes";
    out.push_back(r);
  }
  return out;
}

std::vector<Result> copy_bench(vk::Context& ctx, const Config& cfg) {
  const int64_t n = cfg.quick ? (1 << 20) : (16 << 20);
  const auto v = uniform_floats(n, 1);
  Tensor src = Tensor::from<float>(ctx, v, {n}, "src");
  Tensor dst = Tensor::empty(ctx, {n}, DType::f32, "dst");
  vk::Recorder rec(ctx, timed("copy_vec4"));
  rec.begin();
  ops::copy_vec4(rec, src, dst);
  rec.end();
  rec.run();
  require(dst.download<float>() == v, "copy_vec4: destination differs from source");
  Result r = time_recording(rec, cfg, "copy_vec4", {{"elements", n}, {"bytes_moved", 8 * n}}, "GB/s", 8.0 * n);
  r.check = "bit-exact copy";
  return {r};
}

std::vector<Result> axpy_bench(vk::Context& ctx, const Config& cfg) {
  const int64_t n = cfg.quick ? (1 << 20) : (16 << 20);
  const auto xv = uniform_floats(n, 2), yv = uniform_floats(n, 3);
  Tensor x = Tensor::from<float>(ctx, xv, {n}, "x");
  Tensor y = Tensor::from<float>(ctx, yv, {n}, "y");
  const float alpha = 0.25f;
  vk::Recorder rec(ctx, timed("axpy_vec4"));
  rec.begin();
  ops::axpy(rec, alpha, x, y);
  rec.end();
  rec.run();
  const auto got = y.download<float>();
  for (int64_t i = 0; i < n; ++i) {
    const double want = double(yv[i]) + double(alpha) * xv[i];
    require(std::abs(got[i] - want) <= 1e-6 * (1 + std::abs(want)), "axpy: element " + std::to_string(i) + " wrong");
  }
  Result r = time_recording(rec, cfg, "axpy_vec4", {{"elements", n}, {"bytes_moved", 12 * n}}, "GB/s", 12.0 * n);
  r.check = "every element vs CPU (1e-6 relative)";
  return {r};
}

std::vector<Result> reduce_bench(vk::Context& ctx, const Config& cfg) {
  const int64_t n = cfg.quick ? (1 << 20) : (16 << 20);
  const auto v = uniform_floats(n, 4, 0.0f, 1.0f);
  Tensor x = Tensor::from<float>(ctx, v, {n}, "x");
  Tensor out = Tensor::empty(ctx, {1}, DType::f32, "sum");
  Tensor scratch = ops::make_sum_scratch(ctx, n);
  vk::Recorder rec(ctx, timed("reduce_sum"));
  rec.begin();
  ops::sum(rec, x, out, scratch);
  rec.end();
  rec.run();
  const float first = out.download<float>()[0];
  double exact = 0;
  for (float f : v) exact += f;
  require(std::abs(first - exact) <= 1e-5 * exact, "sum: " + std::to_string(first) + " vs " + std::to_string(exact));
  Result r = time_recording(rec, cfg, "reduce_sum", {{"elements", n}, {"bytes_moved", 4 * n}}, "GB/s", 4.0 * n);
  const float last = out.download<float>()[0];
  require(std::memcmp(&first, &last, 4) == 0, "sum: repeated runs differ in their bits (not deterministic)");
  r.check = "vs double sum (1e-5) and bit-identical over all runs";
  return {r};
}

std::vector<Result> fma_bench(vk::Context& ctx, const Config& cfg) {
  const uint32_t n = cfg.quick ? 16384 : 262144, iters = cfg.quick ? 256 : 2048;
  Tensor out = Tensor::empty(ctx, {int64_t(n)}, DType::f32, "out");
  struct Push {
    uint32_t iters, n;
  };
  vk::Recorder rec(ctx, timed("fma_peak"));
  rec.begin();
  rec.dispatch(ctx.kernel("fma_peak"), {out}, Push{iters, n}, vk::groups_1d(ctx, vk::ceil_div(n, 256)), "fma_peak");
  rec.end();
  rec.run();
  const auto got = out.download<float>();
  for (uint32_t i : {0u, 1u, n / 3, n - 1}) {  // the same recurrences on the CPU in double
    const double f = double(float(i) * 1e-7f), mv[4] = {0.999, 0.998, 0.997, 0.996};
    double total = 0;
    for (int lane = 0; lane < 4; ++lane)
      for (int chain = 0; chain < 8; ++chain) {
        double v = double(float(f + 0.1 * chain));
        for (uint32_t q = 0; q < iters; ++q) v = v * double(float(mv[lane])) + 1e-4;
        total += v;
      }
    require(std::abs(got[i] - total) <= 1e-3 * std::abs(total), "fma_peak: output " + std::to_string(i) + " wrong");
  }
  Result r = time_recording(rec, cfg, "fma_peak", {{"invocations", n}, {"iterations", iters}}, "GFLOP/s",
                            double(n) * iters * 8 * 4 * 2);
  r.check = "4 outputs vs double CPU recurrence (1e-3)";
  return {r};
}

}  // namespace

std::vector<Result> sgemm_bench(vk::Context& ctx, const Config& cfg) {
  const int64_t m = cfg.quick ? 256 : 1024, n = m, k = m;
  const auto av = uniform_floats(m * k, 5), bv = uniform_floats(k * n, 6);
  Tensor A = Tensor::from<float>(ctx, av, {m, k}, "A");
  Tensor B = Tensor::from<float>(ctx, bv, {k, n}, "B");
  Tensor C = Tensor::empty(ctx, {m, n}, DType::f32, "C");
  vk::Recorder rec(ctx, timed("sgemm"));
  rec.begin();
  ops::gemm(rec, A, B, C);
  rec.end();
  rec.run();
  const auto c = C.download<float>();
  std::mt19937 rng(9);
  for (int s = 0; s < 256; ++s) {
    const int64_t i = rng() % m, j = rng() % n;
    double acc = 0, mag = 0;
    for (int64_t q = 0; q < k; ++q) {
      acc += double(av[i * k + q]) * bv[q * n + j];
      mag += std::abs(double(av[i * k + q]) * bv[q * n + j]);
    }
    require(std::abs(c[i * n + j] - acc) <= 1e-5 * mag + 1e-6,
            "sgemm: C[" + std::to_string(i) + "," + std::to_string(j) + "] wrong");
  }
  Result r = time_recording(rec, cfg, "sgemm", {{"M", m}, {"N", n}, {"K", k}}, "GFLOP/s", 2.0 * m * n * k);
  r.check = "256 sampled entries vs double CPU (1e-5 of sum |a b|)";
  return {r};
}

const std::vector<Benchmark>& benchmarks() {
  static const std::vector<Benchmark> all = {
      {"dispatch_overhead", "cost of a dispatch: empty, dependent with barriers, one per submission",
       dispatch_overhead},
      {"copy_vec4", "shader copy, vec4 loads and stores (bandwidth ceiling)", copy_bench},
      {"axpy_vec4", "y += a x, vec4 (bandwidth, read 2 write 1)", axpy_bench},
      {"reduce_sum", "deterministic two-pass sum (fixed order, bit-identical runs)", reduce_bench},
      {"sgemm", "64x64-tiled SGEMM (GPU build: 4x4 register blocks; cpu build: 8x8 by subgroup broadcast)",
       sgemm_bench},
      {"fma_peak", "8 independent vec4 multiply-add chains per invocation (arithmetic ceiling)", fma_bench},
  };
  return all;
}

}  // namespace auface::bench
