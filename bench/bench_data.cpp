// The data path on the CPU, timed with the host clock: the training loader (images decoded,
// aligned and masked per second at the network's input size, on 1 and on 2 threads, from a
// synthetic PNG set), auface synth, and a photo from file to fitted face (detection and 68
// landmarks, alignment and skin mask, the fit).
#include <unistd.h>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "data/dataset.h"
#include "data/synth.h"
#include "fit/fitter.h"
#include "frontend/detect.h"
#include "frontend/prepare.h"
#include "harness.h"
#include "io/image.h"
#include "model/import.h"

namespace auface::bench {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A host-clock result from the per-run times: in ms, or with `images` > 0 in images/s.
Result host_result(const std::string& kernel, nlohmann::json sizes, const std::vector<double>& ns,
                   const std::string& check, double images = 0) {
  Result r;
  r.kernel = kernel;
  r.sizes = std::move(sizes);
  r.wall_ns = stats_of(ns);
  r.gpu_ns = r.wall_ns;
  r.metric = images > 0 ? "images/s" : "ms";
  r.metric_value = images > 0 ? images / (r.wall_ns.median * 1e-9) : r.wall_ns.median * 1e-6;
  r.verified = true;
  r.check = check;
  return r;
}

std::vector<Result> loader_bench(vk::Context& ctx, const Config& cfg) {
  const model::FaceModel m = model::make_test_model();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("auface_bench_loader_" + std::to_string(::getpid()));
  data::SynthOptions so;
  so.subjects = 4, so.frames = cfg.quick ? 2 : 4, so.size = 256, so.seed = 3;
  so.jpeg_share = 0;  // PNG only, so the figure stays comparable across versions
  data::synthesize(ctx, m, dir.string(), so);
  const data::Manifest man = data::read_manifest((dir / "manifest.jsonl").string());
  std::vector<size_t> rows(man.rows.size());
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = i;
  std::vector<Result> out;
  std::vector<float> first;
  for (int threads : {1, 2}) {
    const data::LoadOptions lo{224, true, true, threads};
    std::vector<double> ns;
    for (int i = 0; i < cfg.warmup + cfg.reps; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const data::Batch b = data::load_batch(man, rows, m, lo);
      const double t = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
      if (i >= cfg.warmup) ns.push_back(t);
      require(b.images.size() == rows.size(), "loader: a row is missing from the batch");
      if (first.empty()) first = b.images[0].pixels;
      require(b.images[0].pixels == first, "loader: the batch differs between runs or thread counts");
    }
    out.push_back(host_result("loader_" + std::to_string(threads) + "t",
                              {{"images", rows.size()}, {"source_px", so.size}, {"size", 224}, {"threads", threads}},
                              ns, "every row loaded; the first crop bit-identical across runs and thread counts",
                              double(rows.size())));
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return out;
}

// auface synth end to end: render, augment (blur, noise, JPEG), write images, landmarks,
// params, labels and the manifest. The test model, so the figure is the pipeline's, not ICT's.
std::vector<Result> synth_bench(vk::Context& ctx, const Config& cfg) {
  const model::FaceModel m = model::make_test_model();
  data::SynthOptions so;
  so.subjects = cfg.quick ? 2 : 4, so.frames = 4, so.size = cfg.quick ? 64 : 224, so.seed = 3;
  std::vector<double> ns;
  int64_t images = 0;
  for (int i = 0; i < cfg.warmup + cfg.reps; ++i) {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                      ("auface_bench_synth_" + std::to_string(::getpid()) + "_" + std::to_string(i));
    const auto t0 = std::chrono::steady_clock::now();
    const data::SynthReport rep = data::synthesize(ctx, m, dir.string(), so);
    const double t = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    if (i >= cfg.warmup) ns.push_back(t);
    images = rep.images;
    require(data::read_manifest(rep.manifest).rows.size() == size_t(so.subjects * so.frames),
            "synth: the manifest does not list every image");
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  return {host_result("synth", {{"images", images}, {"size", so.size}}, ns, "the manifest lists every image",
                      double(images))};
}

// One photo from file to fitted face, per step: loading the landmark model (once per process),
// detection + 68 landmarks, alignment + skin mask, and the fit (one face; the model is
// $AUFACE_BENCH_MODEL or the test model). Photos: the two Debian portraits in
// $AUFACE_PORTRAITS_DIR (tools/portraits.sh); without them nothing runs.
std::vector<Result> photo_bench(vk::Context& ctx, const Config& cfg) {
  const char* dir = std::getenv("AUFACE_PORTRAITS_DIR");
  std::vector<std::string> photos;
  for (const char* name : {"astronaut.png", "grace_hopper.jpg"})
    if (dir && std::filesystem::exists(std::filesystem::path(dir) / name))
      photos.push_back((std::filesystem::path(dir) / name).string());
  if (photos.empty()) {
    std::fprintf(stderr,
                 "photo: skipped: no portraits in $AUFACE_PORTRAITS_DIR (bash tools/portraits.sh fetches them)\n");
    return {};
  }
  const char* model_path = std::getenv("AUFACE_BENCH_MODEL");
  const model::FaceModel m = model_path && *model_path ? model::load_model(model_path) : model::make_test_model();
  std::vector<Result> out;
  auto t0 = std::chrono::steady_clock::now();
  frontend::FaceDetector detector;
  out.push_back(host_result("photo/load_landmark_model", {{"model", frontend::default_landmark_model()}},
                            {seconds_since(t0) * 1e9}, "loaded once per process"));
  fit::FitOptions fo;
  if (cfg.quick) fo.landmark_steps = 10, fo.photo_steps = 10;
  for (const std::string& path : photos) {
    const io::Image photo = io::read_image_rgb(path);
    const std::string stem = std::filesystem::path(path).stem().string();
    const nlohmann::json sizes = {{"photo", stem}, {"width", photo.width}, {"height", photo.height}};
    std::vector<double> detect_ns, prepare_ns, fit_ns;
    frontend::PreparedFace face;
    double rmse = 0;
    for (int i = 0; i < cfg.warmup + cfg.reps; ++i) {
      t0 = std::chrono::steady_clock::now();
      const auto found = detector.detect(photo);
      const double td = seconds_since(t0);
      require(found.size() == 1 && found[0].landmarks.size() == 136, "photo: " + stem + ": not exactly one face found");
      t0 = std::chrono::steady_clock::now();
      face = frontend::prepare_face(photo, found[0].landmarks, frontend::PrepareOptions{});
      const double tp = seconds_since(t0);
      t0 = std::chrono::steady_clock::now();
      fit::FaceFitter fitter(ctx, m, {face.crop}, {face.landmarks}, face.mask);
      const fit::FitReport rep = fitter.fit(fo);
      const double tf = seconds_since(t0);
      rmse = rep.landmark_rmse_px;
      require(std::isfinite(rmse), "photo: " + stem + ": the fit diverged");
      if (i >= cfg.warmup) detect_ns.push_back(td * 1e9), prepare_ns.push_back(tp * 1e9), fit_ns.push_back(tf * 1e9);
    }
    out.push_back(host_result("photo/detect+landmarks", sizes, detect_ns, "one face, 68 points"));
    out.push_back(host_result("photo/align+skin_mask", sizes, prepare_ns, "224 px crop and its skin mask"));
    nlohmann::json fit_sizes = sizes;
    fit_sizes["steps"] = fo.landmark_steps + fo.photo_steps;
    fit_sizes["model"] = m.name;
    out.push_back(
        host_result("photo/fit", fit_sizes, fit_ns,
                    "fitter built and run on the crop; landmark RMSE " + std::to_string(rmse) + " px (crop)"));
  }
  return out;
}

}  // namespace

const std::vector<Benchmark>& data_benchmarks() {
  static const std::vector<Benchmark> all = {
      {"loader", "Training loader on the CPU: PNG decode + 5-point alignment + skin mask to 224 px, 1 and 2 threads",
       loader_bench},
      {"synth", "auface synth on the test model: render, blur / noise / JPEG, write images, labels, manifest",
       synth_bench},
      {"photo", "a portrait from file to fitted face: landmark model load, detection + 68 points, align + mask, fit",
       photo_bench},
  };
  return all;
}

}  // namespace auface::bench
