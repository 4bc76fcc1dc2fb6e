#include "harness.h"

#include <algorithm>
#include <cstdio>

#include <chrono>
#include <random>
#include "error.h"

namespace auface::bench {

Stats stats_of(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return Stats{median, v.front(), v.back()};
}

std::vector<float> uniform_floats(size_t n, uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

std::vector<float> normal_floats(size_t n, uint32_t seed, float scale) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = g(rng);
  return v;
}

vk::RecorderOptions timed(const std::string& name) {
  vk::RecorderOptions o;
  o.timing = vk::Timing::Total;
  o.name = name;
  return o;
}

Result time_recording(vk::Recorder& rec, const Config& cfg, std::string kernel, nlohmann::json sizes,
                      std::string metric, double work_per_run) {
  for (int i = 0; i < cfg.warmup; ++i) rec.run();
  std::vector<double> gpu, wall;
  for (int i = 0; i < cfg.reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    rec.run();
    wall.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
    gpu.push_back(rec.gpu_total_ns());
  }
  Result r;
  r.kernel = std::move(kernel);
  r.sizes = std::move(sizes);
  r.gpu_ns = stats_of(gpu);
  r.wall_ns = stats_of(wall);
  r.metric = std::move(metric);
  r.metric_value = r.gpu_ns.median > 0 ? work_per_run / r.gpu_ns.median : 0;
  r.verified = true;
  return r;
}

nlohmann::json run_python_peer(const std::string& script, const std::string& args, const std::string& packages) {
  const std::string cmd = std::string("/usr/bin/python3 ") + AUFACE_SOURCE_DIR + "/bench/" + script + " " + args;
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string text;
  char buf[4096];
  size_t n;
  while (pipe && (n = fread(buf, 1, sizeof buf, pipe)) > 0) text.append(buf, n);
  if (!pipe || pclose(pipe) != 0 || text.find('{') == std::string::npos)
    throw Error("--torch: '" + cmd + "' failed (apt-get install " + packages + ")");
  return nlohmann::json::parse(text.substr(text.find('{')));
}

bool torch_requested() {
  const char* t = std::getenv("AUFACE_BENCH_TORCH");
  return t && *t;
}

}  // namespace auface::bench
