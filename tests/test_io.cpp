// Image and landmark files.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <fstream>

#include "error.h"
#include "io/image.h"
#include "io/landmarks.h"

namespace auface::test {
namespace {

std::string tmp(const std::string& n) { return ::testing::TempDir() + "io_" + n; }

TEST(Io, PngRoundTripKeepsPixelsToEightBits) {
  io::Image img{5, 3, 3, {}};
  for (int i = 0; i < 45; ++i) img.pixels.push_back(float(i % 7) / 6.0f);
  io::write_image(tmp("a.png"), img);
  const auto back = io::read_image_rgb(tmp("a.png"));
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  for (size_t i = 0; i < img.pixels.size(); ++i) ASSERT_NEAR(back.pixels[i], img.pixels[i], 0.5 / 255 + 1e-6) << i;
}

// A 16-bit grey + alpha TIFF whose EXIF orientation says "rotate 90 degrees clockwise to
// view": read upright, as RGB in [0, 1].
TEST(Io, ReadsSixteenBitGreyAlphaAndAppliesTheExifOrientation) {
  const std::string f = tmp("rotated.tif");
  {
    OIIO::ImageSpec spec(4, 2, 2, OIIO::TypeDesc::UINT16);
    spec.attribute("Orientation", 6);
    std::vector<uint16_t> px(4 * 2 * 2, 0);
    px[0] = 65535;                                            // stored top-left: grey 1
    px[2 * (1 * 4 + 3)] = 32768;                              // stored bottom-right: grey 0.5
    for (size_t i = 1; i < px.size(); i += 2) px[i] = 65535;  // opaque
    auto out = OIIO::ImageOutput::create(f);
    ASSERT_TRUE(out && out->open(f, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT16, px.data()));
    out->close();
  }
  const io::Image img = io::read_image_rgb(f);
  ASSERT_EQ(img.width, 2);
  ASSERT_EQ(img.height, 4);
  ASSERT_EQ(img.channels, 3);
  auto at = [&](int x, int y, int c) { return img.pixels[size_t(3 * (y * 2 + x) + c)]; };
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(at(1, 0, c), 1.0f, 1e-4) << "stored top-left is viewed top-right";
    EXPECT_NEAR(at(0, 3, c), 0.5f, 1e-4) << "stored bottom-right is viewed bottom-left";
    EXPECT_NEAR(at(0, 0, c), 0.0f, 1e-4);
  }
}

// The camera's 35 mm-equivalent focal length comes from EXIF when the file has it.
TEST(Io, ReadsTheExifFocalLength) {
  const std::string with = tmp("focal.jpg"), without = tmp("nofocal.jpg");
  for (const std::string& f : {with, without}) {
    OIIO::ImageSpec spec(8, 6, 3, OIIO::TypeDesc::UINT8);
    if (f == with) spec.attribute("Exif:FocalLengthIn35mmFilm", 85);
    std::vector<uint8_t> px(8 * 6 * 3, 128);
    auto out = OIIO::ImageOutput::create(f);
    ASSERT_TRUE(out && out->open(f, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
    out->close();
  }
  EXPECT_DOUBLE_EQ(io::read_image_rgb(with).focal_35mm, 85.0);
  EXPECT_DOUBLE_EQ(io::read_image_rgb(without).focal_35mm, 0.0);
}

// The blur of the synthetic set's augmentation: a flat image stays flat, an impulse spreads
// into a symmetric kernel that keeps the total.
TEST(Io, GaussianBlurKeepsFlatImagesAndTheTotal) {
  io::Image flat{9, 7, 3, std::vector<float>(9 * 7 * 3, 0.25f)};
  for (float v : io::gaussian_blur(flat, 1.2).pixels) EXPECT_NEAR(v, 0.25f, 1e-6f);
  io::Image dot{15, 15, 1, std::vector<float>(15 * 15, 0.0f)};
  dot.pixels[7 * 15 + 7] = 1.0f;
  const io::Image b = io::gaussian_blur(dot, 1.0);
  double total = 0;
  for (float v : b.pixels) total += v;
  EXPECT_NEAR(total, 1.0, 1e-5);
  EXPECT_NEAR(b.pixels[7 * 15 + 6], b.pixels[7 * 15 + 8], 1e-7);
  EXPECT_NEAR(b.pixels[6 * 15 + 7], b.pixels[7 * 15 + 6], 1e-7);
  EXPECT_LT(b.pixels[7 * 15 + 7], 0.2f);
  EXPECT_EQ(io::gaussian_blur(dot, 0.0).pixels, dot.pixels);
}

TEST(Io, BadImagesGiveClearErrors) {
  std::ofstream(tmp("junk.png")) << "not a png";
  try {
    io::read_image_rgb(tmp("junk.png"));
    FAIL();
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("junk.png"), std::string::npos) << e.what(); }
  EXPECT_THROW(io::read_image_rgb(tmp("missing.png")), InputError);
  EXPECT_THROW(io::write_image(tmp("x.unknownext"), io::Image{1, 1, 3, {0, 0, 0}}), InputError);
}

TEST(Io, LandmarksReadPtsAndPlainAndCheckTheCount) {
  std::vector<float> xy;
  for (int i = 0; i < 68; ++i) xy.insert(xy.end(), {float(i), float(2 * i) + 0.5f});
  io::write_pts(tmp("a.pts"), xy);
  EXPECT_EQ(io::read_landmarks(tmp("a.pts")), xy);
  {
    std::ofstream plain(tmp("plain.txt"));
    for (int i = 0; i < 68; ++i) plain << i << " " << 2 * i + 0.5 << "\n";
  }
  EXPECT_EQ(io::read_landmarks(tmp("plain.txt")), xy);
  std::ofstream(tmp("short.txt")) << "1 2\n3 4\n";
  try {
    io::read_landmarks(tmp("short.txt"));
    FAIL();
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("expected 68"), std::string::npos) << e.what(); }
  std::ofstream(tmp("bad.txt")) << "1 x\n";
  EXPECT_THROW(io::read_landmarks(tmp("bad.txt")), InputError);
}

}  // namespace
}  // namespace auface::test
