// The command-line programs, run as a user would run them.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "cli_util.h"
#include "io/image.h"
#include "io/landmarks.h"

namespace {
using auface::test::Browser;
using auface::test::kAuface;
using auface::test::open_in_chromium;
using auface::test::Proc;
using auface::test::run;
}  // namespace

namespace {

const std::string kBench = AUFACE_BENCH_BIN;

// Runs auface-bench with `args` plus --json to a fresh file in the test's temp dir and parses it.
void run_bench_json(const std::string& args, const std::string& name, nlohmann::json& j) {
  const std::string json = ::testing::TempDir() + name;
  std::remove(json.c_str());
  const Proc r = run(kBench + " " + args + " --json " + json);
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(json);
  ASSERT_TRUE(in) << "no JSON written";
  j = nlohmann::json::parse(in);
}

TEST(Bench, QuickRunWritesVerifiedJson) {
  if (kBench.empty()) GTEST_SKIP() << "auface-bench not built (AUFACE_BUILD_BENCH=OFF)";
  nlohmann::json j;
  ASSERT_NO_FATAL_FAILURE(run_bench_json("--quick --all --reps 2 --warmup 1", "auface_bench_quick.json", j));
  EXPECT_FALSE(j["device"]["name"].get<std::string>().empty());
  EXPECT_FALSE(j["device"]["driver_info"].get<std::string>().empty());
  std::set<std::string> kernels;
  for (const auto& res : j["results"]) {
    kernels.insert(res["kernel"].get<std::string>());
    EXPECT_TRUE(res["verified"].get<bool>()) << res.dump();
    EXPECT_GT(res["metric"]["value"].get<double>(), 0.0) << res["kernel"];
    const auto unit = res["metric"]["unit"].get<std::string>();
    if (unit == "MiB" || unit == "% of sgemm") continue;  // planned memory, ratios: nothing timed
    const auto& g = res["gpu_ns"];
    EXPECT_GT(g["median"].get<double>(), 0.0) << res["kernel"];
    EXPECT_LE(g["min"].get<double>(), g["median"].get<double>());
    EXPECT_LE(g["median"].get<double>(), g["max"].get<double>());
    EXPECT_GT(res["wall_ns"]["median"].get<double>(), 0.0);
    EXPECT_GT(res["metric"]["value"].get<double>(), 0.0) << res["kernel"];
  }
  for (const char* k : {"dispatch_overhead/empty", "copy_vec4", "axpy_vec4", "reduce_sum", "sgemm", "fma_peak",
                        "conv vs sgemm (median fwd)", "tiny training step", "resnet50 step memory: total"})
    EXPECT_TRUE(kernels.count(k)) << "missing " << k;
}

TEST(Bench, PlainRunIsTheCeilingsAndTheFittingStep) {
  if (kBench.empty()) GTEST_SKIP();
  nlohmann::json j;
  ASSERT_NO_FATAL_FAILURE(run_bench_json("--quick --reps 1 --warmup 0", "auface_bench_plain.json", j));
  std::set<std::string> benchmarks;
  for (const auto& res : j["results"]) benchmarks.insert(res["benchmark"].get<std::string>());
  const std::set<std::string> want = {"dispatch_overhead", "copy_vec4", "axpy_vec4", "reduce_sum", "sgemm",
                                      "fma_peak",          "step"};
  EXPECT_EQ(benchmarks, want);
  EXPECT_FALSE(j["device"]["kernel_variant"].get<std::string>().empty());
}

TEST(Bench, FilterThatMatchesNothingIsAUsageError) {
  if (kBench.empty()) GTEST_SKIP();
  const Proc r = run(kBench + " --filter no-such-kernel");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--list"), std::string::npos) << r.out;
}

TEST(Bench, ExactFilterAndBatchSelectTheRuns) {
  if (kBench.empty()) GTEST_SKIP();
  // "step" names one benchmark exactly, so resnet_step (which contains it) does not run.
  nlohmann::json j;
  ASSERT_NO_FATAL_FAILURE(
      run_bench_json("--quick --reps 1 --warmup 0 --filter step --batch 2", "auface_bench_batch.json", j));
  int steps = 0;
  for (const auto& res : j["results"]) {
    const auto kernel = res["kernel"].get<std::string>();
    EXPECT_EQ(kernel.rfind("fit step", 0), 0u) << kernel;
    EXPECT_EQ(res["sizes"]["B"].get<int64_t>(), 2) << res.dump();
    steps += kernel == "fit step (photometric stage)";
  }
  EXPECT_EQ(steps, 1);
  const Proc bad = run(kBench + " --batch 0");
  EXPECT_EQ(bad.status, 2) << bad.out;
}

TEST(Bench, JsonToAnUnwritablePlaceFailsCleanly) {
  if (kBench.empty()) GTEST_SKIP();
  const Proc r = run(kBench + " --quick --reps 1 --warmup 0 --filter copy --json /nonexistent-dir/out.json");
  EXPECT_EQ(r.status, 2) << r.out;  // a destination that cannot be created is bad input (io/atomic_file.h)
  EXPECT_NE(r.out.find("/nonexistent-dir/out.json"), std::string::npos) << r.out;
}

}  // namespace

namespace {

TEST(CliModel, MakeTestThenInfoJsonHasTheKeys) {
  const std::string file = ::testing::TempDir() + "cli_test_model.h5";
  const Proc made = run(kAuface + " model make-test -o " + file);
  ASSERT_EQ(made.status, 0) << made.out;
  const Proc r = run(kAuface + " model info " + file + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  for (const char* key :
       {"vertices", "triangles", "identity_modes", "expression_shapes", "landmarks", "aus", "units", "source"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["vertices"].get<int>(), 525);
  EXPECT_EQ(j["landmarks"].get<int>(), 68);
}

TEST(CliModel, InfoOnAMissingOrForeignFileIsAnInputError) {
  const Proc r = run(kAuface + " model info /nonexistent/model.h5");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("/nonexistent/model.h5"), std::string::npos) << r.out;
  EXPECT_EQ(run(kAuface + " model import-ict /nonexistent -o /tmp/x.h5").status, 2);
  EXPECT_EQ(run(kAuface + " model import-ict /tmp -o /tmp/x.h5 --region middle").status, 2);
}

TEST(CliModel, ImportIctGivesTheCountsOfTheIssue) {
  const char* ict = std::getenv("AUFACE_ICT_DIR");
  if (!ict) GTEST_SKIP() << "AUFACE_ICT_DIR not set";
  const std::string file = ::testing::TempDir() + "cli_ict.h5";
  const Proc made = run(kAuface + " model import-ict " + std::string(ict) + " -o " + file);
  ASSERT_EQ(made.status, 0) << made.out;
  const Proc r = run(kAuface + " model info " + file + " --json");
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j["vertices"].get<int>(), 6706);
  EXPECT_EQ(j["identity_modes"].get<int>(), 100);
  EXPECT_EQ(j["expression_shapes"].get<int>(), 53);
  EXPECT_EQ(j["landmarks"].get<int>(), 68);
  EXPECT_EQ(j["aus"].size(), 12u);
}

}  // namespace

namespace {

std::string tmp(const std::string& name) { return ::testing::TempDir() + "cli_render_" + name; }

std::string test_model_file() {
  static const std::string file = [] {
    const std::string f = tmp("model.h5");
    run(kAuface + " model make-test -o " + f);
    return f;
  }();
  return file;
}

TEST(CliRender, WritesImageMeshLandmarksAndParams) {
  const std::string img = tmp("face.png"), mesh = tmp("face.obj"), pts = tmp("face.pts"), params = tmp("used.json");
  for (auto& f : {img, mesh, pts, params}) std::remove(f.c_str());
  std::ofstream(tmp("p.json")) << R"({"pose": {"yaw": 20}, "alpha": {"12": 1.0}})";
  const Proc r =
      run(kAuface + " render --model " + test_model_file() + " --params " + tmp("p.json") + " --size 64 -o " + img +
          " --mesh-out " + mesh + " --landmarks-out " + pts + " --params-out " + params);
  ASSERT_EQ(r.status, 0) << r.out;
  for (auto& f : {img, mesh, pts, params}) EXPECT_TRUE(std::ifstream(f).good()) << f;
  std::ifstream in(pts);
  std::string all((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(all.find("n_points: 68"), std::string::npos);
  const auto j = nlohmann::json::parse(std::ifstream(params));
  EXPECT_NEAR(j["pose"]["yaw"].get<double>(), 20.0, 1e-4);
  EXPECT_NEAR(j["alpha"]["12"].get<double>(), 1.0, 1e-6);
}

TEST(CliRender, BadParametersFailCleanlyWithoutOutput) {
  const std::string img = tmp("bad.png");
  std::remove(img.c_str());
  auto attempt = [&](const std::string& json) {
    std::ofstream(tmp("bad.json")) << json;
    return run(kAuface + " render --model " + test_model_file() + " --params " + tmp("bad.json") + " --size 32 -o " +
               img);
  };
  Proc r = attempt(R"({"beta": [1, 2]})");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("'beta'"), std::string::npos) << r.out;
  r = attempt(R"({"pose": {"yaw": NaN}})");
  EXPECT_EQ(r.status, 2) << r.out;
  r = attempt(R"({"alpha": {"99": 1}})");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("AU99"), std::string::npos) << r.out;
  r = attempt(R"({"colour": 1})");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("unknown key 'colour'"), std::string::npos) << r.out;
  EXPECT_FALSE(std::ifstream(img).good()) << "no partial output";
  r = run(kAuface + " render --model /nonexistent.h5 -o " + img);
  EXPECT_EQ(r.status, 2) << r.out;
}

TEST(CliRender, AMissingImageCodecModuleIsNamedWithItsFix) {
  // OpenImageIO lives in libauface_codec.so, loaded at first use (io/codec.h).
  const std::string img = tmp("nocodec.png");
  std::remove(img.c_str());
  const Proc r = run("AUFACE_CODEC_MODULE=/nonexistent/libauface_codec.so " + kAuface + " render --model " +
                     test_model_file() + " --size 32 -o " + img);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("/nonexistent/libauface_codec.so"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("AUFACE_CODEC_MODULE"), std::string::npos) << r.out;
  EXPECT_FALSE(std::ifstream(img).good()) << "no output";
  // The program itself does not load OpenImageIO's libraries at start (the module does).
  const Proc d = run("readelf -d " + kAuface);
  ASSERT_EQ(d.status, 0) << d.out;
  EXPECT_NE(d.out.find("NEEDED"), std::string::npos) << d.out;
  EXPECT_EQ(d.out.find("OpenImageIO"), std::string::npos) << d.out;
}

TEST(CliRender, RenderMasksWritesOnePngPerAu) {
  const std::string dir = tmp("masks");
  const Proc r = run(kAuface + " model render-masks " + test_model_file() + " -o " + dir + " --size 48");
  ASSERT_EQ(r.status, 0) << r.out;
  for (int au : {1, 2, 4, 12, 15, 27, 45})
    EXPECT_TRUE(std::ifstream(dir + "/AU" + std::to_string(au) + ".png").good()) << "AU" << au;
}

}  // namespace

namespace {

TEST(CliFit, FitsARenderedFaceAndWritesTheResults) {
  const std::string img = tmp("fit_target.png"), pts = tmp("fit_target.pts"), out = tmp("fit_out");
  std::ofstream(tmp("fit_p.json")) << R"({"pose": {"yaw": 15}, "alpha": {"12": 0.7}})";
  ASSERT_EQ(run(kAuface + " render --model " + test_model_file() + " --params " + tmp("fit_p.json") + " --size 64 -o " +
                img + " --landmarks-out " + pts)
                .status,
            0);
  const Proc r = run(kAuface + " fit --model " + test_model_file() + " " + img + " --landmarks " + pts + " -o " + out +
                     " --landmark-steps 60 --photo-steps 40 --quiet");
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* f : {"params.json", "mesh_0.obj", "overlay_0.png", "shape_0.png", "mask_0.png", "landmarks_0.pts",
                        "aus.csv", "report.json"})
    EXPECT_TRUE(std::ifstream(out + "/" + f).good()) << f;
  const auto rep = nlohmann::json::parse(std::ifstream(out + "/report.json"));
  // The landmark stage is solved by gauss-newton: a few iterations (at most 60), then 40 photometric steps.
  ASSERT_EQ(rep["stages"].size(), 2u);
  EXPECT_EQ(rep["stages"][0]["solver"], "gauss-newton");
  EXPECT_LE(rep["stages"][0]["steps"].get<int>(), 60);
  EXPECT_EQ(rep["stages"][1]["steps"].get<int>(), 40);
  EXPECT_EQ(rep["steps"].get<int>(), rep["stages"][0]["steps"].get<int>() + 40);
  EXPECT_LT(rep["landmark_rmse_px"].get<double>(), 2.0);
  EXPECT_EQ(rep["faces"][0]["landmarks"], "file");
  const auto params = nlohmann::json::parse(std::ifstream(out + "/params.json"));
  EXPECT_TRUE(params.contains("pose") && params.contains("beta") && params.contains("alpha"));
  // The pose is reported in the photo's frame: the face's centre stays near the render's (32, 32).
  EXPECT_NEAR(params["pose"]["tx"].get<double>(), 32.0, 3.0);
  EXPECT_NEAR(params["pose"]["yaw"].get<double>(), 15.0, 6.0);
  // --no-align fits the photo as it is (the behaviour before the front end).
  const Proc r2 = run(kAuface + " fit --model " + test_model_file() + " " + img + " --landmarks " + pts + " -o " + out +
                      "_noalign --landmark-steps 60 --photo-steps 40 --quiet --no-align --no-skin-mask");
  ASSERT_EQ(r2.status, 0) << r2.out;
  const auto rep2 = nlohmann::json::parse(std::ifstream(out + "_noalign/report.json"));
  EXPECT_EQ(rep2["faces"][0]["crop"]["size"].get<int>(), 64);
  EXPECT_LT(rep2["landmark_rmse_px"].get<double>(), 2.0);
}

std::string ict_model_file() {
  static const std::string file = [] {
    const std::string f = tmp("ict.h5");
    const char* dir = std::getenv("AUFACE_ICT_DIR");
    if (!dir || run(kAuface + " model import-ict " + std::string(dir) + " -o " + f).status != 0) return std::string();
    return f;
  }();
  return file;
}

std::string portrait(const char* name) {
  const char* d = std::getenv("AUFACE_PORTRAITS_DIR");
  return d ? std::string(d) + "/" + name : std::string();
}

// Column values of the aus.csv row for `name` (header -> value).
std::map<std::string, std::string> csv_row(const std::string& file, const std::string& name) {
  std::ifstream in(file);
  std::string header, line;
  std::getline(in, header);
  auto split = [](const std::string& s) {
    std::vector<std::string> v;
    std::stringstream ss(s);
    std::string x;
    while (std::getline(ss, x, ',')) v.push_back(x);
    if (!s.empty() && s.back() == ',') v.push_back("");
    return v;
  };
  const auto h = split(header);
  while (std::getline(in, line)) {
    const auto v = split(line);
    if (!v.empty() && v[0].find(name) != std::string::npos) {
      std::map<std::string, std::string> m;
      for (size_t i = 0; i < h.size() && i < v.size(); ++i) m[h[i]] = v[i];
      return m;
    }
  }
  return {};
}

// The raw astronaut photo (512 x 512) end to end: dlib finds the face, the fit runs on the
// aligned crop, every output lands in the photo's frame, and the smile reads as AU6 + AU12.
// A face-less image in the same batch fails on its own: exit 2, listed, the rest written.
TEST(CliFit, FitsTheAstronautFromTheRawPhoto) {
  if (ict_model_file().empty() || portrait("astronaut.png").empty() || !std::filesystem::exists("/usr/share/dlib"))
    GTEST_SKIP() << "needs AUFACE_ICT_DIR, AUFACE_PORTRAITS_DIR and libdlib-data";
  const std::string out = tmp("fit_astronaut"), blank = tmp("blank.png");
  std::filesystem::remove_all(out);
  std::filesystem::copy_file(portrait("astronaut.png"), tmp("astronaut.png"),
                             std::filesystem::copy_options::overwrite_existing);
  std::ofstream(tmp("blank.json")) << R"({"pose": {"scale": 0.001, "tx": -50}})";  // the face far off the image
  ASSERT_EQ(run(kAuface + " render --model " + test_model_file() + " --params " + tmp("blank.json") + " --size 96 -o " +
                blank)
                .status,
            0);
  const Proc r = run(kAuface + " fit --model " + ict_model_file() + " " + tmp("astronaut.png") + " " + blank + " -o " +
                     out + " --quiet");
  EXPECT_EQ(r.status, 2) << r.out;  // one image had no face
  EXPECT_NE(r.out.find("no face found in '" + blank + "'"), std::string::npos) << r.out;
  for (const char* f : {"params.json", "mesh_0.obj", "overlay_0.png", "shape_0.png", "mask_0.png", "landmarks_0.pts",
                        "aus.csv", "report.json"})
    EXPECT_TRUE(std::ifstream(out + "/" + f).good()) << f;
  EXPECT_FALSE(std::filesystem::exists(out + "/mesh_1.obj"));
  const auto rep = nlohmann::json::parse(std::ifstream(out + "/report.json"));
  ASSERT_EQ(rep["faces"].size(), 1u);
  ASSERT_EQ(rep["failures"].size(), 1u);
  EXPECT_EQ(rep["faces"][0]["landmarks"], "detected");
  EXPECT_LT(rep["landmark_rmse_px"].get<double>(), 3.0);  // against dlib's points, in the 512 px photo
  const auface::io::Image overlay = auface::io::read_image_rgb(out + "/overlay_0.png");
  EXPECT_EQ(overlay.width, 512);
  const auto row = csv_row(out + "/aus.csv", "astronaut.png");
  ASSERT_FALSE(row.empty());
  EXPECT_EQ(row.at("success"), "1");
  // Her smile: AU12 active. The cheeks' AU6 is there, under tau since the AU prior follows the
  // landmarks' noise (docs/fit.md: 0.13 against 0.37 without it, tau 0.15).
  EXPECT_GT(std::stod(row.at("AU06_r")), 0.05);
  EXPECT_EQ(row.at("AU12_c"), "1");
  EXPECT_EQ(row.at("AU04_c"), "0");
  EXPECT_EQ(row.at("AU15_c"), "0");
  const auto none = csv_row(out + "/aus.csv", "blank.png");
  ASSERT_FALSE(none.empty());
  EXPECT_EQ(none.at("success"), "0");
}

// The real check set's committed faces (assets/realset: a posed neutral, a disgust grimace and
// three neutral faces of a meeting, Pexels) through its scorer, tools/realset_score.py, with
// auface fit's defaults: every face fitted, the present AUs the model has found (AU4 and AU10
// of the grimace), no more than 15 % of the absent labels read active (measured 1 of 22: AU12
// on the grimace; 0.35 of AU4's alone before the AU prior). The whole set: docs/evaluation.md.
TEST(CliFit, TheRealSetsCommittedFacesScoreAboveTheirBar) {
  if (ict_model_file().empty() || !std::filesystem::exists("/usr/share/dlib") || run("test -x /usr/bin/python3").status)
    GTEST_SKIP() << "needs AUFACE_ICT_DIR, libdlib-data and python3";
  const std::string out = tmp("realset"), json = tmp("realset.json");
  std::filesystem::remove_all(out);
  std::filesystem::remove(json);
  const std::string root = std::string(AUFACE_ASSETS_DIR) + "/..";
  const Proc r = run("/usr/bin/python3 " + root + "/tools/realset_score.py --model " + ict_model_file() + " --auface " +
                     kAuface + " --set " + out + "/no-gathered-set --no-clips --quiet -o " + out + " --json " + json +
                     " --faces px_neutral,px_disgust,px_meet_0,px_meet_1,px_meet_2");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto s = nlohmann::json::parse(std::ifstream(json))["summary"];
  EXPECT_EQ(s["fitted"].get<int>(), 5) << s;
  EXPECT_EQ(s["present"].get<int>(), 2) << s;  // AU4, AU10 (AU9 and AU25 are not in the 12-AU model)
  EXPECT_GE(s["recall"].get<double>(), 0.99) << s;
  EXPECT_EQ(s["absent"].get<int>(), 22) << s;
  EXPECT_GE(s["specificity"].get<double>(), 0.85) << s;
}

// A short video (three renders of the test model, encoded by Debian's ffmpeg at test time)
// and the same frames as a folder: one fit with a shared identity, a CSV row per frame,
// identity.json; an unreadable video and a folder without images fail with exit 2.
TEST(CliFit, FitsAVideoAndAFrameFolderAsOneSubject) {
  const std::string frames = tmp("frames"), out = tmp("fit_video"), video = tmp("clip.mp4");
  std::filesystem::remove_all(frames);
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(frames);
  for (int f = 0; f < 3; ++f) {
    std::ofstream(tmp("seq.json")) << R"({"pose": {"yaw": )" << 10 * f - 10 << R"(}, "alpha": {"12": )" << 0.3 * f
                                   << "}}";
    const std::string name = frames + "/f" + std::to_string(f) + ".png";
    ASSERT_EQ(run(kAuface + " render --model " + test_model_file() + " --params " + tmp("seq.json") + " --size 96 -o " +
                  name + " --landmarks-out " + frames + "/f" + std::to_string(f) + ".pts")
                  .status,
              0);
  }
  const std::string lm = " --landmarks " + frames + "/f0.pts " + frames + "/f1.pts " + frames + "/f2.pts";
  Proc r = run(kAuface + " fit --model " + test_model_file() + " " + frames + lm + " -o " + out +
               " --landmark-steps 40 --photo-steps 20 --size 96 --quiet");
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream csv(out + "/aus.csv");
  int rows = 0;
  for (std::string line; std::getline(csv, line);) rows += line.find(",1,") != std::string::npos;
  EXPECT_EQ(rows, 3);
  const auto id = nlohmann::json::parse(std::ifstream(out + "/identity.json"));
  EXPECT_EQ(id["frames"].get<int>(), 3);
  const auto params = nlohmann::json::parse(std::ifstream(out + "/params.json"));
  ASSERT_EQ(params.size(), 3u);
  EXPECT_EQ(params[0]["beta"], params[2]["beta"]);  // one identity
  // Three faces are too few for the person's neutral (default 10): _r is the fitted alpha.
  const auto rep0 = nlohmann::json::parse(std::ifstream(out + "/report.json"));
  EXPECT_FALSE(rep0["neutral"]["applied"].get<bool>());
  // One frame folder: consecutive frames, so the temporal term is on by default.
  EXPECT_GT(rep0["final_terms"]["temporal"].get<double>(), 0.0);
  const auto f2 = csv_row(out + "/aus.csv", frames + "/f2.png");
  ASSERT_FALSE(f2.empty());
  EXPECT_EQ(f2.at("AU12_r"), f2.at("AU12_raw"));
  // With the neutral from two faces and quantile 0 (each AU's least alpha over the frames),
  // _r is the motion from it: max(0, raw - neutral), the neutral in report.json.
  r = run(kAuface + " fit --model " + test_model_file() + " " + frames + lm + " -o " + out + "_neutral" +
          " --landmark-steps 40 --photo-steps 20 --size 96 --quiet --neutral-min-faces 2 --neutral-quantile 0" +
          " --w-temporal 0");  // 0.3 per frame is a fast change: the temporal term would damp it
  ASSERT_EQ(r.status, 0) << r.out;
  const auto nrep = nlohmann::json::parse(std::ifstream(out + "_neutral/report.json"));
  ASSERT_TRUE(nrep["neutral"]["applied"].get<bool>()) << nrep["neutral"];
  double least = 1e9;
  std::vector<std::map<std::string, std::string>> nrows;
  for (int f = 0; f < 3; ++f) {
    nrows.push_back(csv_row(out + "_neutral/aus.csv", frames + "/f" + std::to_string(f) + ".png"));
    ASSERT_FALSE(nrows.back().empty());
    least = std::min(least, std::stod(nrows.back().at("AU12_raw")));
  }
  EXPECT_NEAR(nrep["neutral"]["alpha"]["AU12"].get<double>(), least, 1e-4);
  for (const auto& row : nrows)
    EXPECT_NEAR(std::stod(row.at("AU12_r")), std::max(0.0, std::stod(row.at("AU12_raw")) - least), 2e-4);
  EXPECT_GT(std::stod(nrows[2].at("AU12_raw")), least + 0.2);  // the rendered 0.6 still shows from the 0
  if (run("command -v ffmpeg").status == 0) {
    ASSERT_EQ(run("ffmpeg -y -loglevel error -framerate 5 -i " + frames +
                  "/f%d.png -c:v libx264 -pix_fmt yuv444p -crf 0 " + video)
                  .status,
              0);
    r = run(kAuface + " fit --model " + test_model_file() + " " + video + lm + " -o " + out + "_video" +
            " --landmark-steps 40 --photo-steps 20 --size 96 --quiet");
    ASSERT_EQ(r.status, 0) << r.out;
    const auto rep = nlohmann::json::parse(std::ifstream(out + "_video/report.json"));
    ASSERT_EQ(rep["faces"].size(), 3u);
    EXPECT_EQ(rep["faces"][2]["image"], video + "#2");
    EXPECT_NEAR(rep["faces"][2]["timestamp"].get<double>(), 0.4, 1e-6);  // 5 frames/s
    EXPECT_EQ(csv_row(out + "_video/aus.csv", video + "#2").at("timestamp"), "0.400");
    EXPECT_LT(rep["landmark_rmse_px"].get<double>(), 3.0);
    // In windows of one frame (each read again from the video in its turn), the identity from
    // two keyframes, the temporal term: the same outputs, one identity, a window per frame.
    r = run(kAuface + " fit --model " + test_model_file() + " " + video + lm + " -o " + out + "_windows" +
            " --landmark-steps 40 --photo-steps 20 --size 96 --window 1 --identity-frames 2 --w-temporal 0.3");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("frames/s"), std::string::npos) << r.out;  // the progress line
    const auto wrep = nlohmann::json::parse(std::ifstream(out + "_windows/report.json"));
    ASSERT_EQ(wrep["faces"].size(), 3u);
    ASSERT_EQ(wrep["windows"].size(), 3u);
    EXPECT_EQ(wrep["identity_pass"]["keyframes"], nlohmann::json::array({0, 2}));
    EXPECT_GT(wrep["final_terms"]["temporal"].get<double>(), 0.0);  // frames 1 and 2 ran on from the one before
    EXPECT_EQ(wrep["faces"][1]["image"], video + "#1");
    EXPECT_LT(wrep["landmark_rmse_px"].get<double>(), 3.0);
    const auto wparams = nlohmann::json::parse(std::ifstream(out + "_windows/params.json"));
    ASSERT_EQ(wparams.size(), 3u);
    EXPECT_EQ(wparams[0]["beta"], wparams[2]["beta"]);
    EXPECT_EQ(nlohmann::json::parse(std::ifstream(out + "_windows/identity.json"))["beta"], wparams[1]["beta"]);
    for (int f = 0; f < 3; ++f)
      EXPECT_TRUE(std::filesystem::exists(out + "_windows/shape_" + std::to_string(f) + ".png"));
  }
  std::ofstream(tmp("broken.mp4")) << "not a video";
  r = run(kAuface + " fit --model " + test_model_file() + " " + tmp("broken.mp4") + " -o " + out + "_bad --quiet");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("broken.mp4"), std::string::npos) << r.out;
  std::filesystem::create_directories(tmp("empty_frames"));
  r = run(kAuface + " fit --model " + test_model_file() + " " + tmp("empty_frames") + " -o " + out + "_bad --quiet");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("no image files"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out + "_bad"));
}

// A video with a damaged packet in the middle (ffmpeg's own encoding of three renders played
// three times, bytes flipped in one packet): every other frame is fitted, the damaged one is a
// row with success 0 in its place, with its frame number and time, counted in report.json and
// on the closing line; exit 2, as for a batch with a failed photo.
TEST(CliFit, AVideoWithADamagedPacketIsFittedAroundIt) {
  if (run("command -v ffmpeg && command -v ffprobe").status != 0) GTEST_SKIP() << "needs ffmpeg";
  const std::string frames = tmp("damaged_frames"), out = tmp("fit_damaged"), clean = tmp("clean9.mp4"),
                    bad = tmp("damaged9.mp4");
  std::filesystem::remove_all(frames);
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(frames);
  std::string lm = " --landmarks";
  for (int f = 0; f < 3; ++f) {
    std::ofstream(tmp("dseq.json")) << R"({"pose": {"yaw": )" << 8 * f - 8 << "}}";
    ASSERT_EQ(
        run(kAuface + " render --model " + test_model_file() + " --params " + tmp("dseq.json") + " --size 96 -o " +
            frames + "/f" + std::to_string(f) + ".png --landmarks-out " + frames + "/f" + std::to_string(f) + ".pts")
            .status,
        0);
  }
  for (int k = 0; k < 9; ++k) lm += " " + frames + "/f" + std::to_string(k % 3) + ".pts";
  ASSERT_EQ(run("ffmpeg -y -nostdin -loglevel error -stream_loop 2 -framerate 5 -i " + frames +
                "/f%d.png -c:v libx264 -bf 2 -pix_fmt yuv420p " + clean)
                .status,
            0);
  const Proc probe =
      run("ffprobe -v error -select_streams v -show_entries packet=size,pos -of csv=p=0 " + clean + " | sed -n 5p");
  const size_t comma = probe.out.find(',');
  ASSERT_NE(comma, std::string::npos) << probe.out;
  const long size = std::stol(probe.out.substr(0, comma)), pos = std::stol(probe.out.substr(comma + 1));
  std::string bytes;
  {
    std::ifstream in(clean, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (long k = pos + 8; k < pos + size; ++k) bytes[size_t(k)] = char(bytes[size_t(k)] ^ 0x5a);
  std::ofstream(bad, std::ios::binary) << bytes;
  const Proc r = run(kAuface + " fit --model " + test_model_file() + " " + bad + lm + " -o " + out +
                     " --landmark-steps 30 --photo-steps 10 --size 96 --quiet");
  ASSERT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("did not decode"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("could not be decoded"), std::string::npos) << r.out;
  const auto rep = nlohmann::json::parse(std::ifstream(out + "/report.json"));
  const int undecodable = rep["undecodable_frames"].get<int>();
  EXPECT_GE(undecodable, 1);
  EXPECT_EQ(int(rep["faces"].size()) + undecodable, 9);
  // aus.csv: nine rows in frame order, 0.2 s apart, the damaged ones with success 0.
  std::ifstream csv(out + "/aus.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("name,face_id,frame,timestamp,success,", 0), 0u) << line;
  int row = 0, failed = 0;
  while (std::getline(csv, line)) {
    const auto row_of = csv_row(out + "/aus.csv", bad + "#" + std::to_string(row));
    ASSERT_FALSE(row_of.empty()) << row;
    EXPECT_EQ(row_of.at("frame"), std::to_string(row));
    EXPECT_NEAR(std::stod(row_of.at("timestamp")), 0.2 * row, 1e-3) << row;
    const bool ok = row_of.at("success") == "1";
    failed += !ok;
    EXPECT_EQ(row_of.at("AU12_r").empty(), !ok) << row;
    ++row;
  }
  EXPECT_EQ(row, 9);
  EXPECT_EQ(failed, undecodable);
  // The timeline page: the AUs, head pose and detection over time, the failed frame marked.
  const std::string html = tmp("damaged_timeline.html");
  const Proc page = run(kAuface + " report " + out + " -o " + html);
  ASSERT_EQ(page.status, 0) << page.out;
  std::ifstream in(html);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(text.find("\"timeline\":{\"aus\""), std::string::npos);
  EXPECT_NE(text.find("\"undecodable\":true"), std::string::npos);
  const Browser b = open_in_chromium(html, tmp("damaged_timeline.png"));
  if (!b.found) {
    if (std::getenv("CI")) FAIL() << "CI must have Chromium (.ci/run installs it)";
    GTEST_SKIP() << "Chromium not installed: the timeline page was written but not opened";
  }
  // The loss (one window), the AU bars of the faces, then the timeline's four: intensity,
  // occurrence, pose, detection.
  EXPECT_EQ(b.report_status(), "ok canvases=6") << b.dom.out.substr(0, 3000);
}

// A long video's fit killed (SIGKILL) after two of its six windows: its finished windows are
// kept beside the output (.<name>.partial), a rerun without --resume is refused naming them,
// and --resume finishes with every output byte for byte what an uninterrupted run writes
// (report.json but for its times); the partial folder is gone then.
TEST(CliFit, AKilledVideoFitResumesToTheSameResults) {
  if (run("command -v ffmpeg").status != 0) GTEST_SKIP() << "needs ffmpeg";
  const std::filesystem::path dir = tmp("resume");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::string lm = " --landmarks";
  for (int f = 0; f < 6; ++f) {
    const std::string n = (dir / ("f" + std::to_string(f))).string();
    std::ofstream(dir / "p.json") << R"({"pose": {"yaw": )" << 4 * f - 10 << R"(}, "alpha": {"12": )" << 0.1 * f
                                  << "}}";
    ASSERT_EQ(run(kAuface + " render --model " + test_model_file() + " --params " + (dir / "p.json").string() +
                  " --size 96 -o " + n + ".png --landmarks-out " + n + ".pts")
                  .status,
              0);
    lm += " " + n + ".pts";
  }
  const std::string clip = (dir / "clip.mp4").string();
  ASSERT_EQ(run("ffmpeg -y -nostdin -loglevel error -framerate 5 -i " + (dir / "f%d.png").string() +
                " -c:v libx264 -pix_fmt yuv444p -crf 0 " + clip)
                .status,
            0);
  const std::string fit = kAuface + " fit --model " + test_model_file() + " " + clip + lm +
                          " --size 96 --landmark-steps 30 --photo-steps 200 --window 1 --identity-frames 2 --quiet -o ";
  const std::string full = (dir / "full").string(), cut = (dir / "cut").string(),
                    partial = (dir / ".cut.partial").string();
  ASSERT_EQ(run(fit + full).status, 0);
  // Killed as soon as its second window's record is written.
  std::ofstream(dir / "kill.sh") << fit << cut << " & pid=$!\n"
                                 << "while [ ! -e " << partial << "/.auface-partial/window_000001.json ]; do\n"
                                 << "  kill -0 $pid 2>/dev/null || exit 3; sleep 0.01\ndone\nkill -9 $pid\n";
  ASSERT_EQ(run("bash " + (dir / "kill.sh").string()).status, 0) << "the fit ended before it could be killed";
  EXPECT_FALSE(std::filesystem::exists(cut));
  EXPECT_TRUE(std::filesystem::exists(partial + "/mesh_1.obj"));
  Proc r = run(fit + cut);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--resume"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(partial), std::string::npos) << r.out;
  if (run("command -v flock").status == 0) {  // a run holding the partial folder: a second one is refused
    r = run("flock " + partial + "/.lock " + fit + cut + " --resume");
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("another auface run is writing into"), std::string::npos) << r.out;
  }
  r = run(fit + cut + " --resume");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("resuming after 2 of 6 frames"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(partial));
  EXPECT_FALSE(std::filesystem::exists(cut + "/.auface-partial"));
  auto bytes = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  size_t compared = 0;
  for (const auto& e : std::filesystem::directory_iterator(full)) {
    const std::string name = e.path().filename().string();
    if (name == "report.json") continue;
    EXPECT_EQ(bytes(e.path()), bytes(cut + "/" + name)) << name;
    ++compared;
  }
  EXPECT_GE(compared, 30u);  // aus.csv, params.json, identity.json and five files per frame
  auto untimed = [&](const std::string& folder) {
    nlohmann::json j = nlohmann::json::parse(bytes(folder + "/report.json"));
    for (const char* k : {"seconds", "prepare_seconds", "write_seconds"}) j.erase(k);
    for (auto& w : j["windows"]) w.erase("seconds");
    for (auto& st : j["stages"]) st.erase("seconds");
    j["identity_pass"].erase("seconds");
    return j;
  };
  EXPECT_EQ(untimed(full), untimed(cut));
}

// A corpus of three short clips (the astronaut, two frames each; one clip listed from a list
// file) over two shards: every clip fitted exactly once into its own folder, a rerun skips the
// finished ones, `auface summary` gathers one row per clip; bad shards and lists are refused.
TEST(CliFit, ACorpusIsShardedFittedOnceAndSummarised) {
  if (portrait("astronaut.png").empty() || run("command -v ffmpeg").status != 0)
    GTEST_SKIP() << "needs AUFACE_PORTRAITS_DIR and ffmpeg";
  const std::string corpus = tmp("corpus"), out = tmp("corpus_out"), list = tmp("corpus_list.txt");
  std::filesystem::remove_all(corpus);
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(corpus + "/more");
  for (const char* name : {"a.mp4", "b.mp4", "more/c.mp4"})
    ASSERT_EQ(
        run("ffmpeg -y -nostdin -loglevel error -loop 1 -i " + portrait("astronaut.png") +
            " -frames:v 2 -r 5 -vf scale=256:256,rotate=0.08*n -c:v libx264 -pix_fmt yuv420p " + corpus + "/" + name)
            .status,
        0);
  std::ofstream(list) << "# the third clip\n" << corpus << "/more/c.mp4\n";
  const std::string fit = kAuface + " fit --model " + test_model_file() + " --corpus " + corpus + " " + list + " -o " +
                          out + " --size 64 --landmark-steps 5 --photo-steps 2 --quiet";
  Proc r0 = run(fit + " --shard 0/2");
  ASSERT_EQ(r0.status, 0) << r0.out;
  EXPECT_NE(r0.out.find("2 of 3 videos are this shard's: 2 fitted"), std::string::npos) << r0.out;
  Proc r1 = run(fit + " --shard 1/2");
  ASSERT_EQ(r1.status, 0) << r1.out;
  EXPECT_NE(r1.out.find("1 of 3 videos are this shard's: 1 fitted"), std::string::npos) << r1.out;
  for (const char* name : {"a", "b", "c"}) {
    const auto rep = nlohmann::json::parse(std::ifstream(out + "/" + name + "/report.json"));
    EXPECT_EQ(rep["faces"].size(), 2u) << name;
    EXPECT_GT(rep["final_terms"]["temporal"].get<double>(), 0.0) << name;  // each clip is one sequence
  }
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(out + "/b/report.json"))["images"][0], corpus + "/b.mp4");
  // Again: everything is done, nothing is fitted.
  r0 = run(fit + " --shard 0/2");
  ASSERT_EQ(r0.status, 0) << r0.out;
  EXPECT_NE(r0.out.find("0 fitted (0 with failed frames), 2 done already"), std::string::npos) << r0.out;
  // The summary: one row per clip, two frames each, the AU columns.
  const std::string table = tmp("corpus_summary.csv");
  r0 = run(kAuface + " summary " + out + " -o " + table);
  ASSERT_EQ(r0.status, 0) << r0.out;
  std::ifstream in(table);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("name,input,frames,fitted,failed,undecodable,duration_s,seconds,AU", 0), 0u) << header;
  EXPECT_NE(header.find("_r_mean"), std::string::npos);
  EXPECT_NE(header.find("_c_rate"), std::string::npos);
  std::vector<std::string> rows;
  while (std::getline(in, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].rfind("a," + corpus + "/a.mp4,2,2,0,0,0.200,", 0), 0u) << rows[0];
  // Refused at the door: shards out of range or malformed, a list naming a missing video,
  // --landmarks with a corpus, --shard without --corpus.
  for (const std::string bad : {"2/2", "x", "1/0", "-1/2", "1/"}) {
    const Proc b = run(fit + " --shard " + bad);
    EXPECT_EQ(b.status, 2) << bad << ": " << b.out;
    EXPECT_NE(b.out.find("--shard"), std::string::npos) << b.out;
  }
  std::ofstream(tmp("corpus_bad.txt")) << corpus << "/a.mp4\n" << corpus << "/missing.mp4\n";
  Proc b = run(kAuface + " fit --model " + test_model_file() + " --corpus " + tmp("corpus_bad.txt") + " -o " + out);
  EXPECT_EQ(b.status, 2) << b.out;
  EXPECT_NE(b.out.find("line 2"), std::string::npos) << b.out;
  b = run(kAuface + " fit --model " + test_model_file() + " " + corpus + "/a.mp4 -o " + out + "_x --shard 0/2");
  EXPECT_EQ(b.status, 2) << b.out;
  b = run(kAuface + " summary " + corpus + " -o " + table);
  EXPECT_EQ(b.status, 2) << b.out;
  EXPECT_NE(b.out.find("no finished fit result"), std::string::npos) << b.out;
}

TEST(CliLandmarks, WritesPointsAndPicturesAndRefusesBadInput) {
  if (portrait("grace_hopper.jpg").empty() || !std::filesystem::exists("/usr/share/dlib"))
    GTEST_SKIP() << "needs AUFACE_PORTRAITS_DIR and libdlib-data";
  const std::string out = tmp("landmarks_out");
  std::filesystem::remove_all(out);
  Proc r = run(kAuface + " landmarks " + portrait("grace_hopper.jpg") + " -o " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(auface::io::read_landmarks(out + "/grace_hopper.pts").size(), 136u);
  EXPECT_TRUE(std::ifstream(out + "/grace_hopper_landmarks.png").good());
  const auto det = nlohmann::json::parse(std::ifstream(out + "/detections.json"));
  EXPECT_EQ(det["images"][0]["faces"].size(), 1u);
  // Not an image, a missing landmark model, an unknown --face rule: exit 2, nothing written.
  const std::string bad = tmp("landmarks_bad");
  std::filesystem::remove_all(bad);
  std::ofstream(tmp("not_an_image.png")) << "hello";
  r = run(kAuface + " landmarks " + tmp("not_an_image.png") + " -o " + bad);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("not_an_image.png"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(bad + "/not_an_image.pts"));
  r = run(kAuface + " landmarks " + portrait("grace_hopper.jpg") + " -o " + bad + " --landmark-model /nonexistent.dat");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("libdlib-data"), std::string::npos) << r.out;
  r = run(kAuface + " landmarks " + portrait("grace_hopper.jpg") + " -o " + bad + " --face biggest");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_FALSE(std::filesystem::exists(bad + "/grace_hopper.pts"));
}

// A face rendered through a pinhole (focal 60 px on a 64 px image: 28.7 mm equivalent) and
// fitted with that camera: the camera comes back in the photo's frame as it went in.
TEST(CliFit, FitsThroughAPinholeCameraAndReportsIt) {
  const std::string img = tmp("pin_target.png"), pts = tmp("pin_target.pts"), out = tmp("pin_out");
  std::ofstream(tmp("pin_p.json")) << R"({"pose": {"yaw": 20}, "camera": {"focal_px": 60, "cx": 30, "cy": 33}})";
  ASSERT_EQ(run(kAuface + " render --model " + test_model_file() + " --params " + tmp("pin_p.json") + " --size 64 -o " +
                img + " --landmarks-out " + pts)
                .status,
            0);
  const double f35 = 60.0 * 43.2666 / std::hypot(64.0, 64.0);
  const Proc r = run(kAuface + " fit --model " + test_model_file() + " " + img + " --landmarks " + pts + " -o " + out +
                     " --photo-steps 20 --quiet --focal-mm " + std::to_string(f35));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto params = nlohmann::json::parse(std::ifstream(out + "/params.json"));
  EXPECT_EQ(params["camera"]["model"], "pinhole");
  EXPECT_NEAR(params["camera"]["focal_px"].get<double>(), 60.0, 1e-3);
  EXPECT_NEAR(params["camera"]["cx"].get<double>(), 32.0, 1e-3);  // --focal-mm: the principal point is the centre
  const auto rep = nlohmann::json::parse(std::ifstream(out + "/report.json"));
  EXPECT_EQ(rep["camera"]["focal"][0], "option");
  EXPECT_NEAR(rep["faces"][0]["camera"]["focal_35mm"].get<double>(), f35, 1e-3);
  EXPECT_LT(rep["landmark_rmse_px"].get<double>(), 2.0);
  // The weak perspective is the default and says so.
  const Proc w = run(kAuface + " fit --model " + test_model_file() + " " + img + " --landmarks " + pts + " -o " + out +
                     "_weak --photo-steps 0 --quiet");
  ASSERT_EQ(w.status, 0) << w.out;
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(out + "_weak/params.json"))["camera"]["model"], "weak-perspective");
  // Contradicting camera options: exit 2, the option named, nothing written.
  for (const char* bad : {" --camera weak --focal-mm 50", " --focal-sigma 1", " --camera fisheye"}) {
    const std::string o = out + "_bad";
    const Proc b = run(kAuface + " fit --model " + test_model_file() + " " + img + " --landmarks " + pts + " -o " + o +
                       " --quiet" + bad);
    EXPECT_EQ(b.status, 2) << bad << ": " << b.out;
    EXPECT_NE(b.out.find(std::string(bad).substr(1, 8)), std::string::npos) << b.out;
    EXPECT_FALSE(std::filesystem::exists(o)) << bad;
  }
}

TEST(CliFit, BadInputsFailWithoutOutputs) {
  const std::string out = tmp("fit_bad_out");
  std::ofstream(tmp("few.pts")) << "1 2\n3 4\n";
  Proc r = run(kAuface + " fit --model " + test_model_file() + " " + tmp("fit_target.png") + " --landmarks " +
               tmp("few.pts") + " -o " + out + " --quiet");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("expected 68"), std::string::npos) << r.out;
  r = run(kAuface + " fit --model " + test_model_file() + " /nonexistent.png --landmarks " + tmp("few.pts") + " -o " +
          out);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out)) << "no output folder for a failed fit";
}

}  // namespace

TEST(CliNet, InfoReportsTorchvisionSizesAndTheMemoryPlan) {
  const Proc r = run(kAuface + " net info --arch resnet50 --batch 30 --size 224 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j["parameters"].get<int64_t>(), 25557032);
  EXPECT_GT(j["memory_bytes"]["total"].get<double>(), j["memory_bytes"]["arena"].get<double>());
  EXPECT_EQ(run(kAuface + " net info --arch resnet51").status, 2);
}

TEST(CliNet, InitThenForwardGivesTheMeanFaceParameters) {
  const std::string ck = tmp("net.safetensors"), img = tmp("net_face.png"), out = tmp("net_params.json");
  for (auto& f : {ck, img, out}) std::remove(f.c_str());
  std::ofstream(tmp("net_p.json")) << R"({"pose": {"yaw": 10}})";
  ASSERT_EQ(
      run(kAuface + " render --model " + test_model_file() + " --params " + tmp("net_p.json") + " --size 64 -o " + img)
          .status,
      0);
  Proc r = run(kAuface + " net init --arch tiny --size 64 --model " + test_model_file() + " -o " + ck);
  ASSERT_EQ(r.status, 0) << r.out;
  r = run(kAuface + " net forward --checkpoint " + ck + " " + img + " --model " + test_model_file() + " -o " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(std::ifstream(out));
  EXPECT_NEAR(j["pose"]["yaw"].get<double>(), 0.0, 1e-9);  // zero head: the mean face, frontal
  EXPECT_NEAR(j["pose"]["tx"].get<double>(), 32.0, 1e-4);
  // Bad inputs: clear errors, exit 2, no output written.
  const std::string none = tmp("net_none.json");
  std::remove(none.c_str());
  EXPECT_EQ(run(kAuface + " net forward --checkpoint " + img + " " + img + " -o " + none).status, 2);
  std::ofstream(tmp("garbage.safetensors")) << "garbage";
  r = run(kAuface + " net forward --checkpoint " + tmp("garbage.safetensors") + " " + img + " -o " + none);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("not a valid safetensors file"), std::string::npos) << r.out;
  EXPECT_FALSE(std::ifstream(none).good());
}
