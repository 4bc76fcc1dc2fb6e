// Videos as users have them, made by Debian's ffmpeg inside the test: H.264 with B-frames at
// 720p, odd sizes, 10-bit, a phone's rotation, a variable frame rate, a packet damaged in the
// middle, a file cut short. Every frame must come out, in order, with its time, its pixels as
// ffmpeg's own decoder gives them; a damaged frame comes out failed in its place.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_util.h"
#include "error.h"
#include "io/video.h"

namespace auface {
namespace {

using test::run;

class VideoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (run("command -v ffmpeg && command -v ffprobe").status != 0) GTEST_SKIP() << "ffmpeg is not installed";
    dir_ = std::filesystem::temp_directory_path() / ("auface_video_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // ffmpeg with `args`, writing `name`; the path.
  std::string make(const std::string& name, const std::string& args) const {
    const test::Proc r = run("ffmpeg -y -nostdin -loglevel error " + args + " " + path(name));
    EXPECT_EQ(r.status, 0) << r.out;
    return path(name);
  }
  // ffmpeg's own decoding of `video` (upright, as ffmpeg shows it) as 16-bit RGB frames, its
  // colour conversion with the reader's settings (full chroma interpolation).
  std::vector<std::vector<uint16_t>> reference(const std::string& video, int64_t w, int64_t h) const {
    const std::string raw = path("reference.rgb48");
    const test::Proc r = run(
        "ffmpeg -y -nostdin -loglevel error -i " + video +
        " -sws_flags bicubic+accurate_rnd+full_chroma_int -f rawvideo -pix_fmt rgb48le -fps_mode passthrough " + raw);
    EXPECT_EQ(r.status, 0) << r.out;
    std::ifstream f(raw, std::ios::binary);
    std::vector<std::vector<uint16_t>> frames;
    std::vector<uint16_t> one(size_t(w * h * 3));
    while (f.read(reinterpret_cast<char*>(one.data()), std::streamsize(one.size() * 2))) frames.push_back(one);
    return frames;
  }
  // ffprobe's presentation times of the video's frames, in seconds.
  std::vector<double> times(const std::string& video) const {
    const test::Proc r =
        run("ffprobe -v error -select_streams v -show_entries frame=best_effort_timestamp_time "
            "-of csv=p=0 " +
            video);
    std::istringstream in(r.out);
    std::vector<double> t;
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) t.push_back(std::stod(line));
    return t;
  }
  struct Read {
    std::vector<io::Image> pictures;
    std::vector<io::VideoFrame> frames;
  };
  static Read read_all(const std::string& video) {
    io::VideoReader v(video);
    Read r;
    io::Image img;
    io::VideoFrame f;
    while (v.next(img, f)) {
      r.pictures.push_back(img);
      r.frames.push_back(f);
    }
    return r;
  }
  // Mean absolute difference of a picture and a 16-bit reference frame, in [0, 1].
  static double difference(const io::Image& a, const std::vector<uint16_t>& b) {
    if (a.pixels.size() != b.size()) return 1e9;
    double s = 0;
    for (size_t i = 0; i < b.size(); ++i) s += std::abs(double(a.pixels[i]) - b[i] / 65535.0);
    return s / double(b.size());
  }
  // Every picture is ffmpeg's frame of the same number: closer to it than to its neighbours.
  void expect_frames_of(const Read& got, const std::vector<std::vector<uint16_t>>& ref) const {
    ASSERT_EQ(got.pictures.size(), ref.size());
    for (size_t i = 0; i < ref.size(); ++i) {
      const double same = difference(got.pictures[i], ref[i]);
      EXPECT_LT(same, 1e-4) << "frame " << i;
      if (i + 1 < ref.size()) { EXPECT_LT(same, difference(got.pictures[i], ref[i + 1])) << "frame " << i; }
    }
  }
  std::filesystem::path dir_;
};

TEST_F(VideoTest, ReadsEveryFrameOfA720pH264ClipWithBFramesInOrder) {
  const std::string v = make("b.mp4",
                             "-f lavfi -i testsrc2=s=1280x720:r=25 -frames:v 30 -c:v libx264 -bf 3 -g 12 "
                             "-pix_fmt yuv420p");
  const Read got = read_all(v);
  ASSERT_EQ(got.frames.size(), 30u);
  for (size_t i = 0; i < got.frames.size(); ++i) {
    EXPECT_TRUE(got.frames[i].ok) << i << ": " << got.frames[i].problem;
    EXPECT_NEAR(got.frames[i].timestamp, 0.04 * double(i), 1e-6) << i;
    EXPECT_EQ(got.pictures[i].width, 1280);
    EXPECT_EQ(got.pictures[i].height, 720);
  }
  expect_frames_of(got, reference(v, 1280, 720));
  io::VideoReader again(v);
  EXPECT_NEAR(again.info().fps, 25.0, 1e-9);
  EXPECT_EQ(again.info().frames, 30);
  // By number: forward, then back (from the start again), the same pixels.
  io::Image img;
  io::VideoFrame f;
  ASSERT_TRUE(again.read(20, img, f));
  EXPECT_EQ(img.pixels, got.pictures[20].pixels);
  ASSERT_TRUE(again.read(3, img, f));
  EXPECT_EQ(img.pixels, got.pictures[3].pixels);
  EXPECT_NEAR(f.timestamp, 0.12, 1e-6);
  EXPECT_FALSE(again.read(30, img, f));
}

TEST_F(VideoTest, ReadsOddSizesTenBitsAndARotatedPhoneClip) {
  // 10-bit yuv420p of an odd size (the chroma planes round up).
  const std::string ten =
      make("ten.mkv", "-f lavfi -i testsrc=s=321x239:r=10 -frames:v 6 -c:v ffv1 -pix_fmt yuv420p10le");
  const Read t = read_all(ten);
  ASSERT_EQ(t.pictures.size(), 6u);
  EXPECT_EQ(t.pictures[0].width, 321);
  EXPECT_EQ(t.pictures[0].height, 239);
  expect_frames_of(t, reference(ten, 321, 239));
  // 10 bits reach the pixels: levels finer than 8 bits give (some value off the 1/255 grid).
  bool finer = false;
  for (float p : t.pictures[0].pixels) finer |= std::abs(p * 255.0f - std::round(p * 255.0f)) > 0.05f;
  EXPECT_TRUE(finer);
  // A phone's portrait clip: stored 320x180 with a display matrix turning it by 90 degrees.
  const std::string flat =
      make("flat.mp4", "-f lavfi -i testsrc2=s=320x180:r=25 -frames:v 5 -c:v libx264 -pix_fmt yuv420p");
  expect_frames_of(read_all(flat), reference(flat, 320, 180));
  const std::string turned = make("turned.mp4", "-i " + flat + " -c copy -metadata:s:v:0 rotate=90");
  io::VideoReader r(turned);
  EXPECT_EQ(r.info().rotation, 270);
  EXPECT_EQ(r.info().width, 180);
  EXPECT_EQ(r.info().height, 320);
  const Read got = read_all(turned);
  ASSERT_EQ(got.pictures.size(), 5u);
  EXPECT_EQ(got.pictures[0].width, 180);
  EXPECT_EQ(got.pictures[0].height, 320);
  expect_frames_of(got, reference(turned, 180, 320));  // as ffmpeg shows it: upright
}

TEST_F(VideoTest, GivesEachFrameOfAVariableRateClipItsOwnTime) {
  // 12 frames; from the 6th on the clock jumps half a second (a phone pausing its frame rate).
  const std::string v = make("vfr.mp4",
                             "-f lavfi -i testsrc2=s=160x120:r=25 -frames:v 12 "
                             "-vf setpts='N/25/TB+gte(N\\,6)*0.5/TB' -fps_mode vfr -c:v libx264 "
                             "-pix_fmt yuv420p");
  const std::vector<double> expected = times(v);
  ASSERT_EQ(expected.size(), 12u);
  const Read got = read_all(v);
  ASSERT_EQ(got.frames.size(), 12u);
  for (size_t i = 0; i < 12; ++i) EXPECT_NEAR(got.frames[i].timestamp, expected[i] - expected[0], 1e-3) << i;
  EXPECT_GT(got.frames[6].timestamp - got.frames[5].timestamp, 0.5);
}

TEST_F(VideoTest, ADamagedPacketIsOneFailedFrameAndTheRestStillCome) {
  const std::string v = make("clean.mp4",
                             "-f lavfi -i testsrc2=s=320x240:r=25 -frames:v 20 -c:v libx264 -bf 2 -g 50 "
                             "-pix_fmt yuv420p");
  // The 8th packet in file order (a P- or B-frame): its middle bytes flipped.
  const test::Proc probe =
      run("ffprobe -v error -select_streams v -show_entries packet=pos,size -of csv=p=0 " + v + " | sed -n 8p");
  ASSERT_EQ(probe.status, 0) << probe.out;
  const size_t comma = probe.out.find(',');
  ASSERT_NE(comma, std::string::npos) << probe.out;
  const long size = std::stol(probe.out.substr(0, comma)), pos = std::stol(probe.out.substr(comma + 1));
  ASSERT_GT(size, 64);
  std::string bytes;
  {
    std::ifstream in(v, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (long k = pos + 16; k < pos + size - 4; ++k) bytes[size_t(k)] = char(bytes[size_t(k)] ^ 0x5a);
  const std::string bad = path("damaged.mp4");
  std::ofstream(bad, std::ios::binary) << bytes;
  const Read got = read_all(bad);
  ASSERT_EQ(got.frames.size(), 20u);
  int failed = 0;
  for (size_t i = 0; i < got.frames.size(); ++i) {
    failed += !got.frames[i].ok;
    EXPECT_EQ(got.frames[i].ok, got.frames[i].problem.empty()) << i;
    if (i) { EXPECT_GT(got.frames[i].timestamp, got.frames[i - 1].timestamp) << i; }
  }
  EXPECT_GE(failed, 1);
  EXPECT_LE(failed, 3);
  EXPECT_TRUE(got.frames[0].ok);
  EXPECT_TRUE(got.frames[19].ok);
}

TEST_F(VideoTest, ACutFileGivesItsFramesThenOneFailureAndBadFilesAreRefused) {
  // moov first (faststart) and the data cut at half: the frames before the cut, then the one
  // whose packet the cut went through and one failure saying that the file ends.
  const std::string v = make("whole.mp4",
                             "-f lavfi -i testsrc2=s=320x240:r=25 -frames:v 20 -c:v libx264 "
                             "-pix_fmt yuv420p -movflags +faststart");
  const std::string cut = path("cut.mp4");
  std::filesystem::copy_file(v, cut);
  std::filesystem::resize_file(cut, std::filesystem::file_size(v) / 2);
  const Read got = read_all(cut);
  ASSERT_GE(got.frames.size(), 3u);
  ASSERT_LT(got.frames.size(), 20u);
  EXPECT_FALSE(got.frames.back().ok);
  EXPECT_NE(got.frames.back().problem.find("ends after"), std::string::npos) << got.frames.back().problem;
  size_t ok = 0;
  while (ok < got.frames.size() && got.frames[ok].ok) ++ok;
  EXPECT_GE(ok, 3u);
  int failed = 0;  // the cut packet, the end (B-frames that lost a reference are dropped, not failed)
  for (size_t i = 0; i < got.frames.size(); ++i) {
    failed += !got.frames[i].ok;
    if (i) { EXPECT_GT(got.frames[i].timestamp, got.frames[i - 1].timestamp) << i; }
  }
  EXPECT_LE(failed, 2);
  // Not a video; frames larger than auface reads, refused before anything is decoded.
  std::ofstream(path("text.mp4")) << "not a video";
  EXPECT_THROW(io::VideoReader(path("text.mp4")), InputError);
  EXPECT_THROW(io::VideoReader(path("missing.mp4")), InputError);
  const std::string huge = make("huge.mkv", "-f lavfi -i color=s=8000x7000:r=1 -frames:v 1 -c:v png");
  try {
    io::VideoReader r(huge);
    ADD_FAILURE() << "a 56-megapixel video was opened";
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("8000x7000"), std::string::npos) << e.what(); }
}

}  // namespace
}  // namespace auface
