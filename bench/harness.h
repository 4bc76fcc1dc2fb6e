#pragma once
// The benchmark harness: each benchmark verifies its kernel's result against a CPU
// computation first, then times warm-up + repeated submissions of one recording with GPU
// timestamps (and the host clock around submit + wait), and reports median/min/max.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vk/context.h"
#include "vk/recorder.h"

namespace auface::bench {

struct Config {
  int warmup = 3;
  int reps = 10;
  bool quick = false;            // small sizes: a smoke run (tests use it)
  std::string arch;              // --arch: resnet_step's network (empty: resnet18, or tiny with --quick)
  std::vector<int64_t> batches;  // --batch: the face-op benchmarks' batch sizes (empty: their defaults)
  // The batch sizes to run: --batch if given, else the quick or the full default list.
  std::vector<int64_t> batches_or(std::vector<int64_t> quick_default, std::vector<int64_t> full_default) const {
    if (!batches.empty()) return batches;
    return quick ? quick_default : full_default;
  }
};

struct Stats {
  double median = 0, min = 0, max = 0;
};
Stats stats_of(std::vector<double> v);

struct Result {
  std::string kernel;       // "copy_vec4"
  nlohmann::json sizes;     // {"elements": 16777216}
  Stats gpu_ns, wall_ns;    // per submission
  std::string metric;       // "GB/s", "GFLOP/s", "us/dispatch"
  double metric_value = 0;  // from the median GPU time (wall time where the metric is latency)
  bool verified = false;
  std::string check;  // what the verification compared
};

// Runs `rec` (already recorded) warmup + reps times. `work_per_run` in the metric's unit
// numerator (bytes for GB/s, flops for GFLOP/s); metric = work / median GPU ns.
Result time_recording(vk::Recorder& rec, const Config& cfg, std::string kernel, nlohmann::json sizes,
                      std::string metric, double work_per_run);

struct Benchmark {
  std::string name;
  std::string description;
  std::function<std::vector<Result>(vk::Context&, const Config&)> run;
  // In the plain `auface-bench` run (about a minute on lavapipe): the ceilings and the
  // fitting step. `--all` runs every benchmark, `--filter` searches them all.
  bool standard = false;
};
const std::vector<Benchmark>& benchmarks();       // device ceilings (bench_core.cpp)
const std::vector<Benchmark>& op_benchmarks();    // the face ops (bench_ops.cpp)
const std::vector<Benchmark>& nn_benchmarks();    // the network layers (bench_nn.cpp)
const std::vector<Benchmark>& eval_benchmarks();  // scoring on the CPU (bench_eval.cpp)
const std::vector<Benchmark>& data_benchmarks();  // the training loader on the CPU (bench_data.cpp)
// The SGEMM ceiling benchmark (bench_core.cpp), also run by the network benchmarks.
std::vector<Result> sgemm_bench(vk::Context& ctx, const Config& cfg);

// Runs `/usr/bin/python3 bench/<script> <args>` and parses the JSON object it prints;
// throws naming the command and the Debian packages to install when it fails.
nlohmann::json run_python_peer(const std::string& script, const std::string& args, const std::string& packages);
bool torch_requested();  // auface-bench --torch

// Deterministic inputs and the recorder setting every benchmark uses.
std::vector<float> uniform_floats(size_t n, uint32_t seed, float lo = -1, float hi = 1);
std::vector<float> normal_floats(size_t n, uint32_t seed, float scale);
vk::RecorderOptions timed(const std::string& name);  // Timing::Total

// Thrown by a benchmark whose kernel gave a wrong answer: nothing is timed.
struct VerificationFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};
inline void require(bool ok, const std::string& what) {
  if (!ok) throw VerificationFailed(what);
}

}  // namespace auface::bench
