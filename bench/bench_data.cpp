// The training loader on the CPU (trainer/dataset.h): images decoded, aligned and masked per
// second at the network's input size, on 1 and on 2 threads, from a synthetic set written
// once (PNG, the test model's renders). Timed with the host clock.
#include <unistd.h>
#include <chrono>
#include <filesystem>

#include "harness.h"
#include "model/import.h"
#include "trainer/dataset.h"
#include "trainer/synth.h"

namespace auface::bench {

namespace {

std::vector<Result> loader_bench(vk::Context& ctx, const Config& cfg) {
  const model::FaceModel m = model::make_test_model();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("auface_bench_loader_" + std::to_string(::getpid()));
  train::SynthOptions so;
  so.subjects = 4, so.frames = cfg.quick ? 2 : 4, so.size = 256, so.seed = 3;
  train::synthesize(ctx, m, dir.string(), so);
  const train::Manifest man = train::read_manifest((dir / "manifest.jsonl").string());
  std::vector<size_t> rows(man.rows.size());
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = i;
  std::vector<Result> out;
  std::vector<float> first;
  for (int threads : {1, 2}) {
    const train::LoadOptions lo{224, true, true, threads};
    std::vector<double> ns;
    for (int i = 0; i < cfg.warmup + cfg.reps; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const train::Batch b = train::load_batch(man, rows, m, lo);
      const double t = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
      if (i >= cfg.warmup) ns.push_back(t);
      require(b.images.size() == rows.size(), "loader: a row is missing from the batch");
      if (first.empty()) first = b.images[0].pixels;
      require(b.images[0].pixels == first, "loader: the batch differs between runs or thread counts");
    }
    Result r;
    r.kernel = "loader_" + std::to_string(threads) + "t";
    r.sizes = {{"images", rows.size()}, {"source_px", so.size}, {"size", 224}, {"threads", threads}};
    r.wall_ns = stats_of(ns);
    r.gpu_ns = r.wall_ns;
    r.metric = "images/s";
    r.metric_value = double(rows.size()) / (r.wall_ns.median * 1e-9);
    r.verified = true;
    r.check = "every row loaded; the first crop bit-identical across runs and thread counts";
    out.push_back(r);
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return out;
}

}  // namespace

const std::vector<Benchmark>& data_benchmarks() {
  static const std::vector<Benchmark> all = {
      {"loader", "Training loader on the CPU: PNG decode + 5-point alignment + skin mask to 224 px, 1 and 2 threads",
       loader_bench},
  };
  return all;
}

}  // namespace auface::bench
