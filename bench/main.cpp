// auface-bench: named kernels, verified first, then timed with GPU timestamps.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "harness.h"
#include "io/atomic_file.h"
#include "version.h"
#include "vk/result.h"

using namespace auface;

int main(int argc, char** argv) {
  CLI::App app{"auface-bench: verified GPU timings of auface kernels on the chosen Vulkan device"};
  app.set_version_flag("--version", std::string("auface-bench ") + AUFACE_VERSION_STRING);
  bench::Config cfg;
  std::string json_path, filter, device;
  bool list = false, all_benchmarks = false;
  app.add_option("--json", json_path, "Also write the results as JSON to this file");
  app.add_option("--filter", filter,
                 "Run only the benchmark of this name, or if none has it, those whose name contains it");
  app.add_option("--reps", cfg.reps, "Timed repetitions per kernel (median reported)")->check(CLI::Range(1, 100000));
  app.add_option("--warmup", cfg.warmup, "Untimed runs before timing")->check(CLI::Range(0, 100000));
  app.add_flag("--quick", cfg.quick, "Small sizes (a smoke run)");
  app.add_option("--batch", cfg.batches,
                 "Batch sizes of the face-op benchmarks (assemble, project, chain, step), e.g. --batch 1 8")
      ->check(CLI::Range(int64_t(1), int64_t(65535)));
  app.add_option("--arch", cfg.arch, "Network of resnet_step (tiny, resnet18, resnet34, resnet50; its batch: --batch)");
  app.add_flag("--list", list, "List the benchmarks and exit (* = in the plain run)");
  app.add_flag("--all", all_benchmarks,
               "Run every benchmark (the plain run: the device ceilings and one fitting step, about a minute on "
               "lavapipe)");
  std::string model_path;
  bool torch = false;
  app.add_flag("--torch", torch, "Also time the same math in PyTorch on the CPU (needs --model, python3-torch)");
  app.add_option("--model", model_path, "Face model for the op benchmarks (default: the procedural test model)")
      ->check(CLI::ExistingFile);
  app.add_option("--device", device, "Vulkan device index or part of its name (default: $AUFACE_DEVICE or automatic)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) { return app.exit(e) == 0 ? 0 : 2; }
  std::vector<bench::Benchmark> all = bench::benchmarks();
  for (const auto& b : bench::op_benchmarks()) all.push_back(b);
  for (const auto& b : bench::nn_benchmarks()) all.push_back(b);
  for (const auto& b : bench::eval_benchmarks()) all.push_back(b);
  for (const auto& b : bench::data_benchmarks()) all.push_back(b);
  // The plain run: every ceiling and the fitting step at B = 1 (unless --batch says otherwise).
  for (auto& b : all)
    b.standard = b.name == "dispatch_overhead" || b.name == "copy_vec4" || b.name == "axpy_vec4" ||
                 b.name == "reduce_sum" || b.name == "sgemm" || b.name == "fma_peak" || b.name == "step";
  if (list) {
    for (const auto& b : all)
      std::printf("%-20s %s %s\n", b.name.c_str(), b.standard ? "*" : " ", b.description.c_str());
    return 0;
  }
  if (!model_path.empty()) setenv("AUFACE_BENCH_MODEL", model_path.c_str(), 1);
  if (torch) setenv("AUFACE_BENCH_TORCH", "1", 1);
  try {
    vk::ContextOptions opt;
    if (!device.empty()) opt.device = device;
    vk::Context ctx(opt);
    const auto& caps = ctx.caps();
    std::printf("device: %s (%s, %s), Vulkan %s, %s kernels\n", caps.name.c_str(), caps.type.c_str(),
                caps.driver_info.c_str(), caps.api_version_string().c_str(), ctx.kernel_variant().c_str());
    const bool plain = filter.empty() && !all_benchmarks;
    if (plain && cfg.batches.empty()) cfg.batches = {1};
    std::vector<const bench::Benchmark*> chosen;
    const bool exact = std::any_of(all.begin(), all.end(), [&](const auto& b) { return b.name == filter; });
    for (const auto& b : all) {
      if (plain ? !b.standard
                : !filter.empty() && (exact ? b.name != filter : b.name.find(filter) == std::string::npos))
        continue;
      chosen.push_back(&b);
    }
    if (chosen.empty()) throw InputError("--filter '" + filter + "' matches no benchmark (see --list)");
    std::printf("%-30s %-28s %11s %11s %11s %11s %14s\n", "kernel", "size", "gpu med us", "gpu min us", "gpu max us",
                "wall med us", "metric");
    nlohmann::json results = nlohmann::json::array();
    int failures = 0, ran = 0;
    for (const bench::Benchmark* bp : chosen) {
      const bench::Benchmark& b = *bp;
      std::fprintf(stderr, "[%d/%zu] %s\n", ++ran, chosen.size(), b.name.c_str());
      try {
        for (const auto& r : b.run(ctx, cfg)) {
          std::string size = r.sizes.dump();
          if (size.size() > 28) size = size.substr(0, 25) + "...";
          std::printf("%-30s %-28s %11.1f %11.1f %11.1f %11.1f %8.3f %s\n", r.kernel.c_str(), size.c_str(),
                      r.gpu_ns.median / 1e3, r.gpu_ns.min / 1e3, r.gpu_ns.max / 1e3, r.wall_ns.median / 1e3,
                      r.metric_value, r.metric.c_str());
          auto st = [](const bench::Stats& s) {
            return nlohmann::json{{"median", s.median}, {"min", s.min}, {"max", s.max}};
          };
          results.push_back({{"kernel", r.kernel},
                             {"benchmark", b.name},
                             {"sizes", r.sizes},
                             {"gpu_ns", st(r.gpu_ns)},
                             {"wall_ns", st(r.wall_ns)},
                             {"metric", {{"unit", r.metric}, {"value", r.metric_value}}},
                             {"verified", r.verified},
                             {"check", r.check},
                             {"reps", cfg.reps},
                             {"warmup", cfg.warmup}});
        }
      } catch (const bench::VerificationFailed& e) {
        ++failures;
        std::printf("%-30s VERIFICATION FAILED: %s (not timed)\n", b.name.c_str(), e.what());
        results.push_back({{"kernel", b.name}, {"benchmark", b.name}, {"verified", false}, {"error", e.what()}});
      }
    }
    if (!json_path.empty()) {
      nlohmann::json j;
      j["auface_version"] = AUFACE_VERSION_STRING;
      j["device"] = {{"name", caps.name},
                     {"type", caps.type},
                     {"driver", caps.driver_name},
                     {"driver_info", caps.driver_info},
                     {"api_version", caps.api_version_string()},
                     {"vendor_id", caps.vendor_id},
                     {"device_id", caps.device_id},
                     {"kernel_variant", ctx.kernel_variant()}};
      j["config"] = {{"reps", cfg.reps}, {"warmup", cfg.warmup},  {"quick", cfg.quick}, {"batches", cfg.batches},
                     {"filter", filter}, {"all", all_benchmarks}, {"arch", cfg.arch}};
      j["results"] = results;
      io::write_atomically(json_path, [&](std::ostream& out) { out << j.dump(2) << "\n"; });
      std::printf("wrote %s\n", json_path.c_str());
    }
    return failures ? 1 : 0;
  } catch (const vk::NoVulkan& e) {
    std::fprintf(stderr, "auface-bench: error: %s\n", e.what());
    return 3;
  } catch (const InputError& e) {
    std::fprintf(stderr, "auface-bench: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "auface-bench: error: %s\n", e.what());
    return 1;
  }
}
