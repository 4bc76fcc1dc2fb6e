// Hostile inputs (issue 17's reproductions): each ends with a clear message and exit status 2,
// quickly, without writing the output.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "cli_util.h"
#include "error.h"
#include "io/image.h"
#include "io/landmarks.h"

namespace fs = std::filesystem;
using auface::test::kAuface;
using auface::test::Proc;
using auface::test::run;

namespace {

// Per test (ctest runs tests as parallel processes: fixtures must not share folders).
fs::path work(const std::string& name) {
  const auto* t = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d =
      fs::path(::testing::TempDir()) / ("auface_reliability_" + std::string(t ? t->name() : "") + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

const std::string& test_model() {
  static const std::string m = [] {
    const fs::path p = work("model") / "test.h5";
    EXPECT_EQ(run(kAuface + " model make-test -o " + p.string()).status, 0);
    return p.string();
  }();
  return m;
}

void expect_input_error(const Proc& p, const std::string& says) {
  EXPECT_EQ(p.status, 2) << p.out;
  EXPECT_NE(p.out.find(says), std::string::npos) << "expected '" << says << "' in: " << p.out;
}

// A PNG whose header claims w x h pixels, with no pixel data (chunks with their CRCs).
std::string png_header_only(uint32_t w, uint32_t h) {
  std::array<uint32_t, 256> table{};
  for (uint32_t n = 0; n < 256; ++n) {
    uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  auto be = [](uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16 & 255), char(v >> 8 & 255), char(v & 255)};
  };
  auto chunk = [&](const std::string& type, const std::string& data) {
    const std::string body = type + data;
    uint32_t c = 0xffffffffu;
    for (unsigned char b : body) c = table[(c ^ b) & 255] ^ (c >> 8);
    return be(uint32_t(data.size())) + body + be(c ^ 0xffffffffu);
  };
  const std::string ihdr = be(w) + be(h) + std::string{8, 2, 0, 0, 0};  // 8-bit RGB
  const std::string empty_zlib("\x78\x9c\x03\x00\x00\x00\x00\x01", 8);  // far too little data
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", empty_zlib) + chunk("IEND", "");
}

}  // namespace

TEST(Reliability, DevicesAndPipesAreRefusedNotRead) {
  const fs::path d = work("devices");
  auface::io::write_image((d / "face.png").string(),
                          auface::io::Image{64, 64, 3, std::vector<float>(64 * 64 * 3, 0.5f)});
  const auto t0 = std::chrono::steady_clock::now();
  expect_input_error(run(kAuface + " fit --model " + test_model() + " " + (d / "face.png").string() +
                         " --landmarks /dev/zero -o " + (d / "out").string()),
                     "not a regular file");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
  ASSERT_EQ(mkfifo((d / "params.fifo").c_str(), 0600), 0);
  expect_input_error(run(kAuface + " render --model " + test_model() + " --params " + (d / "params.fifo").string() +
                         " -o " + (d / "x.png").string()),
                     "not a regular file");
  EXPECT_FALSE(fs::exists(d / "out"));
  EXPECT_FALSE(fs::exists(d / "x.png"));
  // Where a photo, a video, a face model or a checkpoint is expected (issue 38, item 1): a
  // device, a symbolic link to one, a pipe without a writer (each under a timeout, so that a
  // regression fails instead of hanging the suite).
  ASSERT_EQ(mkfifo((d / "photo.fifo").c_str(), 0600), 0);
  ASSERT_EQ(mkfifo((d / "clip.mp4").c_str(), 0600), 0);
  fs::create_symlink("/dev/zero", d / "zero.png");
  const std::string t = "timeout 60 " + kAuface;
  const std::string out = " -o " + (d / "out").string();
  for (const std::string& photo :
       {std::string("/dev/zero"), (d / "zero.png").string(), (d / "photo.fifo").string(), (d / "clip.mp4").string()}) {
    expect_input_error(run(t + " fit --model " + test_model() + " " + photo + out), "not a regular file");
    expect_input_error(run(t + " landmarks " + photo + out), "not a regular file");
  }
  expect_input_error(run(t + " fit --model /dev/zero " + (d / "face.png").string() + out), "not a regular file");
  expect_input_error(run(t + " model info /dev/zero"), "not a regular file");
  expect_input_error(run(t + " model info " + (d / "photo.fifo").string()), "not a regular file");
  expect_input_error(run(t + " reconstruct --checkpoint /dev/zero " + (d / "face.png").string() + out),
                     "not a regular file");
  EXPECT_FALSE(fs::exists(d / "out"));
}

TEST(Reliability, HugeAndTruncatedImagesAreRefused) {
  const fs::path d = work("images");
  for (uint32_t side : {20000u, 100000u}) {
    std::ofstream(d / "huge.png", std::ios::binary) << png_header_only(side, side);
    const auto t0 = std::chrono::steady_clock::now();
    expect_input_error(run(kAuface + " landmarks " + (d / "huge.png").string() + " -o " + (d / "lm").string()),
                       "downscale it first");
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 20.0) << side;
  }
  std::vector<float> px(256 * 256 * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = float((i * 7919) % 255) / 255.0f;
  auface::io::write_image((d / "whole.jpg").string(), auface::io::Image{256, 256, 3, px});
  std::ifstream in(d / "whole.jpg", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 2000u);
  std::ofstream(d / "cut.jpg", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_NO_THROW(auface::io::read_image_rgb((d / "whole.jpg").string()));
  try {
    auface::io::read_image_rgb((d / "cut.jpg").string());
    ADD_FAILURE() << "a truncated JPEG was read without complaint";
  } catch (const auface::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--allow-truncated"), std::string::npos) << e.what();
  }
  // Allowed: what decoded (the top half, exactly as in the whole file; JPEG greys the rest)
  // with the damage named.
  std::string damage;
  const auface::io::Image whole = auface::io::read_image_rgb((d / "whole.jpg").string());
  const auface::io::Image cut = auface::io::read_image_rgb((d / "cut.jpg").string(), &damage);
  EXPECT_NE(damage.find("cut.jpg' is truncated"), std::string::npos) << damage;
  ASSERT_EQ(cut.pixels.size(), whole.pixels.size());
  EXPECT_EQ(std::vector<float>(cut.pixels.begin(), cut.pixels.begin() + 256 * 16 * 3),
            std::vector<float>(whole.pixels.begin(), whole.pixels.begin() + 256 * 16 * 3));
  damage = "stale";
  (void)auface::io::read_image_rgb((d / "whole.jpg").string(), &damage);
  EXPECT_EQ(damage, "");
  // Through a command: refused (2, nothing written), or used with a warning.
  expect_input_error(run(kAuface + " landmarks " + (d / "cut.jpg").string() + " -o " + (d / "lm_cut").string()),
                     "--allow-truncated");
  const Proc allowed =
      run(kAuface + " landmarks " + (d / "cut.jpg").string() + " --allow-truncated -o " + (d / "lm_cut").string());
  EXPECT_NE(allowed.out.find("warning: image '" + (d / "cut.jpg").string() + "' is truncated"), std::string::npos)
      << allowed.out;
  // A PNG that decodes to nothing stays refused even so.
  std::ofstream(d / "cut.png", std::ios::binary) << png_header_only(64, 64);
  expect_input_error(
      run(kAuface + " landmarks " + (d / "cut.png").string() + " --allow-truncated -o " + (d / "lm_png").string()),
      "nothing of it could be decoded");
}

// The exit-status rule of every writer: a destination that cannot be created is the user's to
// fix (2); only a write that starts and then fails is a runtime failure (1).
TEST(Reliability, UnwritableDestinationsAreBadInput) {
  const fs::path d = work("unwritable");
  const fs::path ro = d / "readonly";
  fs::create_directories(ro);
  fs::create_directories(d / "folder.png");
  expect_input_error(run(kAuface + " render --model " + test_model() + " --size 32 -o " + (d / "folder.png").string()),
                     "is a folder");
  expect_input_error(run(kAuface + " model make-test -o " + (d / "no" / "such" / "m.h5").string()), "");
  if (::geteuid() == 0) GTEST_SKIP() << "root writes into read-only folders; the rest needs an ordinary user";
  fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
  expect_input_error(run(kAuface + " render --model " + test_model() + " --size 32 -o " + (ro / "f.png").string()),
                     "f.png");
  expect_input_error(run(kAuface + " model make-test -o " + (ro / "m.h5").string()), "writable");
  fs::permissions(ro, fs::perms::owner_all);
}

TEST(Reliability, NumbersAndKeysAreValidatedAtTheBoundary) {
  const fs::path d = work("numbers");
  const std::string fit = kAuface + " fit --model " + test_model() + " nothing.png -o " + (d / "out").string() + " ";
  expect_input_error(run(fit + "--w-au-corr nan"), "--w-au-corr: 'nan' must be a number >= 0");
  expect_input_error(run(fit + "--lr nan"), "--lr: 'nan' must be a number > 0");
  expect_input_error(run(fit + "--tau inf"), "option --tau: 'inf' is not a finite number");
  // Finite doubles that a float cannot hold (issue 38, item 14): refused, not used as inf or 0.
  expect_input_error(run(fit + "--epsilon 1e308"), "option --epsilon: '1e308' is outside the range of a 32-bit float");
  expect_input_error(run(fit + "--tau 1e308"), "option --tau: '1e308' is outside the range");
  expect_input_error(run(fit + "--epsilon 1e-308"), "option --epsilon: '1e-308' is outside the range");
  expect_input_error(run(fit + "--w-deformation -1"), "must be a number >= 0");
  expect_input_error(run(fit + "--w-photo -1e6"), "must be a number >= 0");
  expect_input_error(run(kAuface + " prior from-labels x.csv --smoothing nan -o " + (d / "p.json").string()),
                     "'nan' must be");
  for (const auto& [params, says] :
       std::vector<std::pair<std::string, std::string>>{{R"({"pose": {"yawn": 1}})", "pose.yawn"},
                                                        {R"({"alpha": {"1abc": 0.5}})", "not a FACS number"},
                                                        {R"({"alpha": {"99999999999": 0.5}})", "not a FACS number"}}) {
    std::ofstream(d / "p.json") << params;
    expect_input_error(run(kAuface + " render --model " + test_model() + " --params " + (d / "p.json").string() +
                           " -o " + (d / "x.png").string()),
                       says);
    EXPECT_FALSE(fs::exists(d / "x.png"));
  }
  // 68 identical landmarks: no face to crop.
  auface::io::write_image((d / "face.png").string(),
                          auface::io::Image{64, 64, 3, std::vector<float>(64 * 64 * 3, 0.5f)});
  auface::io::write_pts((d / "same.pts").string(), std::vector<float>(136, 30.0f));
  expect_input_error(run(kAuface + " fit --model " + test_model() + " " + (d / "face.png").string() + " --landmarks " +
                         (d / "same.pts").string() + " -o " + (d / "out").string()),
                     "landmarks are degenerate");
  EXPECT_FALSE(fs::exists(d / "out" / "params.json"));
}

TEST(Reliability, LandmarkWriterKeepsEveryPointReadable) {
  const fs::path d = work("pts");
  std::vector<float> xy(136, 1.5f);
  xy[10] = 3.0e38f;  // a projected landmark far outside: "%.4f" is 45 characters long
  xy[11] = -3.0e38f;
  auface::io::write_pts((d / "far.pts").string(), xy);
  const std::vector<float> back = auface::io::read_landmarks((d / "far.pts").string(), 68);
  EXPECT_EQ(back.size(), 136u);
  EXPECT_FLOAT_EQ(back[10], 3.0e38f);
  std::vector<float> bad(136, 1.0f);
  bad[3] = std::nanf("");
  EXPECT_THROW(auface::io::write_pts((d / "nan.pts").string(), bad), auface::Error);
  EXPECT_FALSE(fs::exists(d / "nan.pts"));
}

namespace {

// Two small renders of the test model with their landmarks, for quick fits.
struct Faces {
  fs::path dir;
  std::string fit(const std::string& image, const fs::path& out, const std::string& extra = "") const {
    return kAuface + " fit --model " + test_model() + " " + (dir / (image + ".png")).string() + " --landmarks " +
           (dir / (image + ".pts")).string() + " --size 64 --landmark-steps 10 --photo-steps 10 --quiet -o " +
           out.string() + " " + extra;
  }
};
const Faces& faces() {
  static const Faces f = [] {
    Faces x{work("faces")};
    for (const char* name : {"a", "b"}) {
      std::ofstream(x.dir / "p.json") << (name[0] == 'a' ? R"({"pose": {"yaw": 10}})" : R"({"pose": {"yaw": -15}})");
      EXPECT_EQ(run(kAuface + " render --model " + test_model() + " --params " + (x.dir / "p.json").string() +
                    " --size 96 -o " + (x.dir / (std::string(name) + ".png")).string() + " --landmarks-out " +
                    (x.dir / (std::string(name) + ".pts")).string())
                    .status,
                0);
    }
    return x;
  }();
  return f;
}

std::set<std::string> listing(const fs::path& d) {
  std::set<std::string> s;
  for (const auto& e : fs::directory_iterator(d)) s.insert(e.path().filename().string());
  return s;
}

}  // namespace

TEST(Reliability, OutputFoldersAreReplacedWholeOrRefused) {
  const fs::path d = work("transactions");
  // A folder of the user's: refused, untouched; --overwrite replaces it whole.
  fs::create_directories(d / "mine");
  std::ofstream(d / "mine" / "notes.txt") << "keep me";
  expect_input_error(run(faces().fit("a", d / "mine")), "--overwrite");
  EXPECT_EQ(listing(d / "mine"), std::set<std::string>{"notes.txt"});
  ASSERT_EQ(run(faces().fit("a", d / "mine", "--overwrite")).status, 0);
  EXPECT_FALSE(fs::exists(d / "mine" / "notes.txt"));
  EXPECT_TRUE(fs::exists(d / "mine" / "report.json"));
  // auface's own folder is replaced whole: nothing of the older run stays beside the new one.
  std::ofstream(d / "mine" / "mesh_7.obj") << "from an older run";
  ASSERT_EQ(run(faces().fit("b", d / "mine")).status, 0);
  EXPECT_FALSE(fs::exists(d / "mine" / "mesh_7.obj"));
  // An input inside the output folder would be replaced: refused before any work.
  fs::copy_file(faces().dir / "a.png", d / "mine" / "a.png");
  fs::copy_file(faces().dir / "a.pts", d / "mine" / "a.pts");
  expect_input_error(run(kAuface + " fit --model " + test_model() + " " + (d / "mine" / "a.png").string() +
                         " --landmarks " + (d / "mine" / "a.pts").string() + " -o " + (d / "mine").string()),
                     "inside the output folder");
  // Every input counts, the prior and the landmark model too (issue 38, item 7).
  std::ofstream(d / "mine" / "p.json") << "{}";
  expect_input_error(run(faces().fit("a", d / "mine", "--prior " + (d / "mine" / "p.json").string() + " --overwrite")),
                     "inside the output folder");
  EXPECT_TRUE(fs::exists(d / "mine" / "p.json"));
  // A folder of the user's with a report.json of its own is still the user's (only the marker
  // says auface wrote it; issue 38, item 6).
  fs::create_directories(d / "theirs");
  std::ofstream(d / "theirs" / "notes.txt") << "keep me";
  std::ofstream(d / "theirs" / "report.json") << "{}";
  expect_input_error(run(faces().fit("a", d / "theirs")), "--overwrite");
  EXPECT_TRUE(fs::exists(d / "theirs" / "notes.txt"));
  // -o naming a file, or a folder under a file: refused at once.
  std::ofstream(d / "file") << "x";
  expect_input_error(run(faces().fit("a", d / "file")), "not a folder");
  expect_input_error(run(faces().fit("a", d / "file" / "sub")), "cannot create");
  // What a run killed by a signal left beside the folder (its process gone) is removed by the
  // next run into it (issue 38, item 18); a live process's is not touched.
  const Proc gone = run("sh -c 'echo $$'");
  const std::string dead = gone.out.substr(0, gone.out.find('\n'));
  fs::create_directories(d / (".mine.tmp." + dead + ".0"));
  std::ofstream(d / (".mine.tmp." + dead + ".0") / "mesh_0.obj") << "partial";
  fs::create_directories(d / (".mine.old." + dead + ".3"));
  fs::create_directories(d / ".mine.tmp.1.0");  // pid 1 is alive
  ASSERT_EQ(run(faces().fit("a", d / "mine", "--overwrite")).status, 0);
  EXPECT_FALSE(fs::exists(d / (".mine.tmp." + dead + ".0")));
  EXPECT_FALSE(fs::exists(d / (".mine.old." + dead + ".3")));
  EXPECT_TRUE(fs::exists(d / ".mine.tmp.1.0"));
  fs::remove_all(d / ".mine.tmp.1.0");
  // No temporary folders are left behind by any of this.
  for (const auto& name : listing(d)) EXPECT_EQ(name.find(".tmp."), std::string::npos) << name;
}

// Landmarks that are not the photo's (scaled, shifted or negated off it) are bad input, named,
// refused before any warp (issue 38, item 2: x1000 spun for minutes in the crop's warp).
TEST(Reliability, LandmarksOffThePhotoAreRefused) {
  const fs::path d = work("offphoto");
  const std::vector<float> good = auface::io::read_landmarks((faces().dir / "a.pts").string());
  const std::vector<std::pair<std::string, std::function<float(float, size_t)>>> bad = {
      {"x1000", [](float v, size_t) { return v * 1000; }},
      {"shifted", [](float v, size_t) { return v + 1e7f; }},
      {"negated", [](float v, size_t) { return -v; }}};
  for (const auto& [name, change] : bad) {
    std::vector<float> lm = good;
    for (size_t k = 0; k < lm.size(); ++k) lm[k] = change(lm[k], k);
    const fs::path pts = d / (name + ".pts");
    auface::io::write_pts(pts.string(), lm);
    const Proc p = run(kAuface + " fit --model " + test_model() + " " + (faces().dir / "a.png").string() +
                       " --landmarks " + pts.string() + " --size 64 --quiet -o " + (d / name).string());
    EXPECT_EQ(p.status, 2) << name << ": " << p.out;
    EXPECT_NE(p.out.find("lie outside"), std::string::npos) << name << ": " << p.out;
    EXPECT_NE(p.out.find(pts.filename().string()), std::string::npos) << p.out;
  }
  // The photo's own landmarks still fit.
  EXPECT_EQ(run(faces().fit("a", d / "good")).status, 0);
}

TEST(Reliability, TwoRunsIntoOneFolderDoNotMix) {
  const fs::path d = work("concurrent");
  for (int round = 0; round < 3; ++round) {
    const Proc p = run("(" + faces().fit("a", d / "out") + " & " + faces().fit("b", d / "out") + " & wait)");
    ASSERT_TRUE(fs::exists(d / "out" / "report.json")) << p.out;
    std::ifstream in(d / "out" / "report.json");
    const auto j = nlohmann::json::parse(in);
    const std::string image = j["images"][0];
    // Every file in the folder is from the run report.json names.
    std::ifstream csv(d / "out" / "aus.csv");
    std::string header, row;
    std::getline(csv, header);
    std::getline(csv, row);
    EXPECT_EQ(row.rfind(image + ",", 0), 0u) << row << " vs " << image;
    EXPECT_EQ(listing(d / "out").count("mesh_0.obj"), 1u);
    for (const auto& name : listing(d)) EXPECT_EQ(name.find(".tmp."), std::string::npos) << name;
  }
}

// Writes that cannot succeed (issue 38, items 3-5 and 8): a pipe or device as the file to
// write is refused before anything is written (as root a rename would have replaced
// /dev/full); a PNG onto a full disk is an error that leaves nothing, not a truncated file
// with success; a landmarks run where every photo fails leaves the older result as it was;
// a report page never replaces a file it reads or one that is not a page.
TEST(Reliability, WritesThatCannotSucceedFailAndLeaveTheOldFiles) {
  const fs::path d = work("writes");
  ASSERT_EQ(mkfifo((d / "out.fifo").c_str(), 0600), 0);
  const std::string render = kAuface + " render --model " + test_model();
  expect_input_error(run(render + " -o " + (d / "out.fifo").string()), "device or pipe");
  expect_input_error(run(render + " -o " + (d / "f.png").string() + " --params-out " + (d / "out.fifo").string()),
                     "device or pipe");
  EXPECT_FALSE(fs::exists(d / "f.png"));
  // A 16 KiB file system (where this machine lets a test mount one).
  fs::create_directories(d / "small");
  if (run("mount -t tmpfs -o size=16k tmpfs " + (d / "small").string()).status == 0) {
    const Proc p = run(render + " --size 1024 -o " + (d / "small" / "big.png").string());
    EXPECT_EQ(p.status, 1) << p.out;
    EXPECT_NE(p.out.find("disk full"), std::string::npos) << p.out;
    EXPECT_TRUE(listing(d / "small").empty()) << "nothing is left behind";
    const Proc j = run(render + " --size 1024 -o " + (d / "small" / "big.jpg").string());
    EXPECT_EQ(j.status, 1) << j.out;
    EXPECT_TRUE(listing(d / "small").empty()) << "nothing is left behind";
    run("umount " + (d / "small").string());
  }
  // Labels that make a prior its own reader refuses, and an AU given twice (issue 38, item 16).
  {
    std::ofstream zero(d / "zero.csv"), twice(d / "twice.csv");
    zero << "name";
    twice << "name";
    for (int au : {1, 2, 4, 6, 7, 10, 12, 14, 15, 17, 23, 24}) zero << ",AU" << au, twice << ",AU" << au;
    zero << "\n";
    twice << ",AU01\n";
    for (int r = 0; r < 4; ++r) {
      zero << "f" << r << ".png";
      for (int k = 0; k < 12; ++k) zero << ",0";
      zero << "\n";
      twice << "f" << r << ".png";
      for (int k = 0; k < 13; ++k) twice << "," << (r + k) % 2;
      twice << "\n";
    }
  }
  expect_input_error(
      run(kAuface + " prior from-labels " + (d / "twice.csv").string() + " -o " + (d / "p.json").string()),
      "two columns for AU1");
  expect_input_error(
      run(kAuface + " prior from-labels " + (d / "zero.csv").string() + " --smoothing 0 -o " + (d / "p.json").string()),
      "--smoothing > 0");
  EXPECT_FALSE(fs::exists(d / "p.json"));
  // A file where a folder is to be made: named, exit 2 (issue 38, item 17: it was exit 1 with
  // the raw "filesystem error: cannot create directories").
  std::ofstream(d / "a_file") << "x";
  expect_input_error(
      run(kAuface + " synth --model " + test_model() + " --subjects 1 --size 32 -o " + (d / "a_file").string()),
      "cannot create the folder");
  // landmarks: a good run, then one where every photo fails, into the same folder.
  auface::io::write_image((d / "blank.png").string(),
                          auface::io::Image{64, 64, 3, std::vector<float>(64 * 64 * 3, 0.5f)});
  const fs::path lm = d / "lm";
  fs::create_directories(lm);
  std::ofstream(lm / "detections.json") << "{\"kept\": true}\n";  // an earlier result
  std::ofstream(lm / ".auface-output") << "written by auface landmarks\n";
  expect_input_error(run(kAuface + " landmarks " + (d / "blank.png").string() + " " + (d / "missing.png").string() +
                         " -o " + lm.string()),
                     "no face found");
  EXPECT_EQ(listing(lm), (std::set<std::string>{".auface-output", "detections.json"}));
  // report: not over its own input, not over a file that is not a page.
  const fs::path fit = d / "fit";
  fs::create_directories(fit);
  std::ofstream(fit / "report.json") << "{\"faces\": []}\n";
  expect_input_error(run(kAuface + " report " + fit.string() + " -o " + (fit / "report.json").string()),
                     "not an HTML page");
  expect_input_error(
      run(kAuface + " report " + (fit / "report.json").string() + " -o " + (fit / "report.json").string()),
      "is one of the inputs");
  std::ofstream(d / "notes.txt") << "mine\n";
  expect_input_error(run(kAuface + " report " + fit.string() + " -o " + (d / "notes.txt").string()),
                     "not an HTML page");
  ASSERT_EQ(run(kAuface + " report " + fit.string() + " -o " + (d / "page.html").string()).status, 0);
  EXPECT_EQ(run(kAuface + " report " + fit.string() + " -o " + (d / "page.html").string()).status, 0)
      << "a page is replaced by a page";
}

TEST(Reliability, RenderWritesItsFilesAllOrNothing) {
  const fs::path d = work("render");
  const std::string render = kAuface + " render --model " + test_model() + " --size 64 -o " + (d / "f.png").string();
  expect_input_error(run(render + " --mesh-out " + (d / "no" / "such" / "f.obj").string()), "does not exist");
  expect_input_error(run(render + " --params-out " + (d / "f.png").string()), "two outputs");
  fs::create_directories(d / "folder.obj");
  expect_input_error(run(render + " --mesh-out " + (d / "folder.obj").string()), "is a folder");
  EXPECT_FALSE(fs::exists(d / "f.png")) << "nothing is written when one destination is bad";
  ASSERT_EQ(run(render + " --params-out " + (d / "p.json").string() + " --mesh-out " + (d / "f.obj").string()).status,
            0);
  EXPECT_TRUE(fs::exists(d / "f.png") && fs::exists(d / "p.json") && fs::exists(d / "f.obj"));
  for (const auto& name : listing(d)) EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
}
