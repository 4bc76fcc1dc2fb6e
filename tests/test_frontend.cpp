// The photo front end: alignment and its maps back, the skin mask, dlib detection on the
// two Debian portraits, and fits through detection, alignment and back-mapping.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_processing/shape_predictor.h>
#include <Eigen/Dense>

#include "error.h"
#include "fit/fitter.h"
#include "fit/sequence.h"
#include "frontend/align.h"
#include "frontend/detect.h"
#include "frontend/draw.h"
#include "frontend/predictor_io.h"
#include "frontend/prepare.h"
#include "frontend/skin.h"
#include "io/atomic_file.h"
#include "model_fixtures.h"
#include "ops/project.h"
#include "shape_metrics.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=FrontendTest.*): VkTest fails any validation message.
class FrontendTest : public VkTest {};

namespace fs = std::filesystem;
using frontend::Similarity;

std::string portraits_dir() {
  const char* d = std::getenv("AUFACE_PORTRAITS_DIR");
  return d ? d : "";
}
#define AUFACE_REQUIRE_PORTRAITS() \
  if (portraits_dir().empty())     \
  GTEST_SKIP() << "AUFACE_PORTRAITS_DIR is not set (tools/test.sh sets it from tools/portraits.sh)"

bool have_landmark_model() { return fs::exists(frontend::default_landmark_model()); }

// The mean face of a model rendered frontal-ish: its 68 landmarks in a size x size image.
std::vector<float> model_landmarks(const model::FaceModel& m, int64_t size, float yaw = 0.2f) {
  render::FaceParams p = render::default_params(m, size);
  std::vector<double> S;
  for (uint32_t l : m.landmarks)
    for (int c = 0; c < 3; ++c) S.push_back(m.mean[3 * l + c]);
  const std::vector<double> pose = {0.05, yaw, 0.1, p.pose[3], p.pose[4], p.pose[5]};
  const auto X = ops::ref::project_forward(1, model::kLandmarks, pose, S, ops::model_center(m.mean, m.landmarks));
  std::vector<float> xy;
  for (int i = 0; i < model::kLandmarks; ++i) xy.push_back(float(X[3 * i])), xy.push_back(float(X[3 * i + 1]));
  return xy;
}

TEST(Align, SimilarityFitRecoversAKnownTransformAndInverts) {
  Similarity t;
  t.a = 1.7 * std::cos(0.3), t.b = 1.7 * std::sin(0.3), t.tx = -40, t.ty = 12;
  std::vector<double> from, to;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 300);
  for (int i = 0; i < 7; ++i) {
    const double x = u(rng), y = u(rng);
    const auto p = t.apply(x, y);
    from.insert(from.end(), {x, y});
    to.insert(to.end(), {p[0], p[1]});
  }
  const Similarity f = frontend::fit_similarity(from, to);
  EXPECT_NEAR(f.a, t.a, 1e-9);
  EXPECT_NEAR(f.b, t.b, 1e-9);
  EXPECT_NEAR(f.tx, t.tx, 1e-7);
  EXPECT_NEAR(f.ty, t.ty, 1e-7);
  EXPECT_NEAR(f.scale(), 1.7, 1e-9);
  EXPECT_NEAR(f.angle(), 0.3, 1e-9);
  const auto back = f.inverse().apply(to[0], to[1]);
  EXPECT_NEAR(back[0], from[0], 1e-9);
  EXPECT_NEAR(back[1], from[1], 1e-9);
}

TEST(Align, CropPutsTheFivePointsOnTheTemplate) {
  const auto lm = model_landmarks(test_model(), 500, 0.0f);
  const Similarity t = frontend::crop_transform(lm, 224);
  const auto five = frontend::five_points(t.map(lm));
  const auto tmpl = frontend::crop_template(224);
  double se = 0;
  for (size_t i = 0; i < 10; ++i) se += (five[i] - tmpl[i]) * (five[i] - tmpl[i]);
  EXPECT_LT(std::sqrt(se / 5), 12.0);  // a least-squares fit to fixed proportions, not exact
  std::vector<float> bad = lm;
  bad[7] = std::nanf("");
  EXPECT_THROW(frontend::crop_transform(bad, 224), InputError);
}

// Projecting with pose_to_photo(pose, U) (and camera_through(camera, U) for a pinhole) equals
// mapping the crop's projection by U.
TEST(Align, PoseMapsBackToThePhotoExactly) {
  const auto& m = test_model();
  std::vector<double> S;
  for (uint32_t l : m.landmarks)
    for (int c = 0; c < 3; ++c) S.push_back(m.mean[3 * l + c]);
  const auto c = ops::model_center(m.mean, m.landmarks);
  const std::vector<float> pose = {0.1f, -0.3f, 0.2f, 40.0f, 110.0f, 120.0f};
  Similarity U;
  U.a = 2.3 * std::cos(-0.4), U.b = 2.3 * std::sin(-0.4), U.tx = 301, U.ty = -17;
  const auto p2 = frontend::pose_to_photo(pose, U);
  auto d = [](const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); };
  for (const std::vector<float>& cam : {std::vector<float>{}, std::vector<float>{1.0f / 150, 90, 130}}) {
    const auto cam2 = frontend::camera_through(cam, U);
    ASSERT_EQ(cam2.size(), cam.size());
    const auto Xc = ops::ref::project_forward(1, model::kLandmarks, d(pose), S, c, d(cam));
    const auto Xp = ops::ref::project_forward(1, model::kLandmarks, d(p2), S, c, d(cam2));
    double persp = 0;  // how far the pinhole moves the points from the weak perspective
    const auto Xw = ops::ref::project_forward(1, model::kLandmarks, d(pose), S, c);
    for (int i = 0; i < model::kLandmarks; ++i) {
      const auto want = U.apply(Xc[3 * i], Xc[3 * i + 1]);
      EXPECT_NEAR(Xp[3 * i], want[0], 2e-4) << i;
      EXPECT_NEAR(Xp[3 * i + 1], want[1], 2e-4) << i;
      persp = std::max(persp, std::abs(Xc[3 * i] - Xw[3 * i]));
    }
    if (!cam.empty()) { EXPECT_GT(persp, 0.5) << "the test camera must be a visible perspective"; }
  }
}

TEST(Align, WarpMovesContentWhereTheTransformSays) {
  io::Image img{64, 48, 3, std::vector<float>(64 * 48 * 3, 0.0f)};
  for (int y = 20; y < 24; ++y)
    for (int x = 10; x < 14; ++x)
      for (int ch = 0; ch < 3; ++ch) img.pixels[size_t(3 * (y * 64 + x) + ch)] = 1.0f;  // square centred (12, 22)
  Similarity t;
  t.a = 2.0, t.tx = 5, t.ty = -3;  // (12, 22) -> (29, 41)
  const io::Image w = frontend::warp(img, t, 80, 80, "triangle");
  double sx = 0, sy = 0, s = 0;
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 80; ++x) {
      const double v = w.pixels[size_t(3 * (y * 80 + x))];
      sx += v * (x + 0.5), sy += v * (y + 0.5), s += v;
    }
  EXPECT_NEAR(sx / s, 29.0, 0.05);
  EXPECT_NEAR(sy / s, 41.0, 0.05);
  EXPECT_NEAR(s, 16 * 4, 1.0);  // area scales by 4
}

TEST(Draw, BlendPutsAPictureAtItsOffsetAndRefusesOneThatDoesNotFit) {
  io::Image img{5, 4, 3, std::vector<float>(5 * 4 * 3, 0.2f)};
  const io::Image over{2, 2, 3, std::vector<float>(2 * 2 * 3, 1.0f)};
  frontend::blend(img, over, {1.0f, 0.5f, 0.0f, 2.0f}, 0.5f, 3, 1);
  const auto px = [&](int64_t x, int64_t y) { return img.pixels[size_t(3 * (y * 5 + x))]; };
  EXPECT_FLOAT_EQ(px(3, 1), 0.2f * 0.5f + 0.5f);    // alpha 1 at half opacity
  EXPECT_FLOAT_EQ(px(4, 1), 0.2f * 0.75f + 0.25f);  // alpha 0.5
  EXPECT_FLOAT_EQ(px(3, 2), 0.2f);                  // alpha 0
  EXPECT_FLOAT_EQ(px(4, 2), 0.2f * 0.5f + 0.5f);    // alpha clamped to 1
  EXPECT_FLOAT_EQ(px(2, 1), 0.2f);                  // outside the picture
  EXPECT_FLOAT_EQ(px(3, 0), 0.2f);
  EXPECT_THROW(frontend::blend(img, over, std::vector<float>(4, 1.0f), 1.0f, 4, 0), Error);
  EXPECT_THROW(frontend::blend(img, over, std::vector<float>(3, 1.0f), 1.0f, 0, 0), Error);
}

// A skin-coloured face with a hair-coloured fringe, a green occluder on one cheek and a blue
// background: the mask keeps the skin and drops the rest.
TEST(Skin, MaskKeepsSkinAndDropsOccludersAndBackground) {
  const int64_t size = 160;
  const auto lm = model_landmarks(test_model(), size, 0.0f);
  std::vector<float> outline;
  for (int i = 0; i <= 16; ++i) outline.insert(outline.end(), {lm[2 * i], lm[2 * i + 1]});
  for (int i = 26; i >= 17; --i) outline.insert(outline.end(), {lm[2 * i], lm[2 * i + 1]});
  io::Image img{size, size, 3, std::vector<float>(size_t(size * size * 3))};
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  enum Kind { Background, Skin, Occluder };
  std::vector<int> kind(size_t(size * size));
  const float ox = lm[2 * 2], oy = lm[2 * 30 + 1];  // the occluder: a box on the left cheek
  for (int64_t y = 0; y < size; ++y)
    for (int64_t x = 0; x < size; ++x) {
      const size_t i = size_t(y * size + x);
      const bool in = frontend::inside_polygon(outline, double(x) + 0.5, double(y) + 0.5);
      const bool occ = in && x >= ox && x < ox + 18 && y >= oy - 8 && y < oy + 8;
      kind[i] = occ ? Occluder : in ? Skin : Background;
      const float shade = 0.85f + 0.15f * float(y) / float(size);  // luma changes over the face
      const std::array<float, 3> c = occ  ? std::array<float, 3>{0.2f, 0.6f, 0.25f}
                                     : in ? std::array<float, 3>{0.85f * shade, 0.62f * shade, 0.5f * shade}
                                          : std::array<float, 3>{0.2f, 0.3f, 0.7f};
      for (int ch = 0; ch < 3; ++ch)
        img.pixels[3 * i + size_t(ch)] = std::clamp(c[size_t(ch)] + noise(rng), 0.0f, 1.0f);
    }
  const frontend::SkinModel sm = frontend::fit_skin_model(img, lm);
  EXPECT_GT(sm.samples, 1000);
  const auto mask = frontend::skin_mask(img, sm);
  double sum[3] = {0, 0, 0}, n[3] = {0, 0, 0};
  for (size_t i = 0; i < mask.size(); ++i) sum[kind[i]] += mask[i], n[kind[i]] += 1;
  ASSERT_GT(n[Occluder], 100);
  EXPECT_GT(sum[Skin] / n[Skin], 0.97);
  EXPECT_LT(sum[Occluder] / n[Occluder], 0.02);
  EXPECT_LT(sum[Background] / n[Background], 0.01);
  // A face outline outside the image cannot be modelled: a clear error.
  std::vector<float> away = lm;
  for (size_t i = 0; i < away.size(); ++i) away[i] += 1000.0f;
  EXPECT_THROW(frontend::fit_skin_model(img, away), InputError);
}

TEST(Detect, MissingOrWrongLandmarkModelSaysWhatToInstall) {
  try {
    frontend::FaceDetector d("/nonexistent/shape_predictor.dat");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/shape_predictor.dat"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("libdlib-data"), std::string::npos) << e.what();
  }
  const std::string junk = (fs::temp_directory_path() / "auface_not_a_predictor.dat").string();
  std::ofstream(junk) << "not a dlib model";
  EXPECT_THROW(frontend::FaceDetector d(junk), InputError);
  fs::remove(junk);
}

TEST(Detect, FacesRuleSelectsAndRejects) {
  EXPECT_EQ(frontend::select_faces(3, "largest", "x.png"), (std::vector<size_t>{0}));
  EXPECT_EQ(frontend::select_faces(3, "all", "x.png"), (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(frontend::select_faces(3, "2", "x.png"), (std::vector<size_t>{2}));
  EXPECT_THROW(frontend::select_faces(3, "3", "x.png"), InputError);
  EXPECT_THROW(frontend::select_faces(3, "biggest", "x.png"), InputError);
  try {
    frontend::select_faces(0, "largest", "empty.png");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no face found in 'empty.png'"), std::string::npos) << e.what();
  }
}

// The detector's order and the following of a face through a video, on boxes: a weak
// detection (the astronaut's mission patch in a zoomed frame scored 0.08, the face 1.43, and
// the patch's box was the larger) comes after the confident faces; a frame takes the face
// that overlaps the previous frame's, else the fallback.
TEST(Detect, WeakDetectionsComeLastAndFramesFollowTheirFace) {
  const auto box = [](float x0, float y0, float side, double score) {
    frontend::DetectedFace f;
    f.x0 = x0, f.y0 = y0, f.x1 = x0 + side, f.y1 = y0 + side, f.score = score;
    return f;
  };
  std::vector<frontend::DetectedFace> faces = {box(100, 342, 105, 0.08), box(158, 65, 104, 1.43),
                                               box(400, 60, 60, 0.9)};
  frontend::order_faces(faces);
  EXPECT_EQ(faces[0].score, 1.43);  // confident, larger
  EXPECT_EQ(faces[1].score, 0.9);   // confident, smaller
  EXPECT_EQ(faces[2].score, 0.08);  // weak, though the largest box
  EXPECT_NEAR(frontend::box_overlap(box(0, 0, 10, 1), box(5, 0, 10, 1)), 50.0f / 150.0f, 1e-6f);
  EXPECT_EQ(frontend::box_overlap(box(0, 0, 10, 1), box(20, 0, 10, 1)), 0.0f);
  // The previous frame's face sat at (400, 60): that one continues, not the largest.
  EXPECT_EQ(frontend::follow_face(faces, box(396, 64, 62, 1), 0), 1u);
  // Nothing overlaps enough (IoU < kFollowOverlap): the fallback.
  EXPECT_EQ(frontend::follow_face(faces, box(300, 300, 40, 1), 0), 0u);
}

TEST(Detect, TheEmbeddedFaceDetectorIsDlibs) {
  std::ostringstream dlibs;
  dlib::serialize(dlib::get_frontal_face_detector(), dlibs);
  EXPECT_GT(frontend::embedded_face_detector().size(), 100000u);
  EXPECT_TRUE(dlibs.str() == frontend::embedded_face_detector()) << "rebuild: dlib's detector changed";
}

// frontend/predictor_io.h's reader gives dlib's predictor bit for bit (the same serialisation
// as dlib's own reader's result), and refuses what it does not fully understand without
// touching its output: a truncated file, another version, a delta that cannot round-trip.
TEST(Detect, ThePredictorReaderGivesDlibsPredictorExactly) {
  if (!have_landmark_model()) GTEST_SKIP() << "no dlib landmark model (libdlib-data)";
  const std::string bytes = io::read_text_file(frontend::default_landmark_model(), int64_t(1) << 30, "landmark model");
  dlib::shape_predictor fast, slow;
  ASSERT_TRUE(frontend::read_shape_predictor(bytes, fast));
  {
    std::istringstream in(bytes);
    dlib::deserialize(slow, in);
  }
  std::ostringstream a, b;
  dlib::serialize(fast, a);
  dlib::serialize(slow, b);
  EXPECT_EQ(fast.num_parts(), 68u);
  EXPECT_TRUE(a.str() == b.str()) << "the fast reader's predictor differs from dlib's";
  EXPECT_TRUE(b.str() == bytes) << "dlib's serialisation of the file is not the file";

  dlib::shape_predictor untouched;
  for (size_t cut : {size_t(0), size_t(1), size_t(7), size_t(1000), bytes.size() / 2, bytes.size() - 1})
    EXPECT_FALSE(frontend::read_shape_predictor(std::string_view(bytes).substr(0, cut), untouched)) << cut;
  std::string other = bytes;
  other[1] = 2;  // version 2
  EXPECT_FALSE(frontend::read_shape_predictor(other, untouched));
  EXPECT_EQ(untouched.num_parts(), 0u);
}

// A two-part predictor written field by field as dlib writes one: read as dlib reads it when its
// anchors are the feature pixels' nearest parts; refused when an anchor is not (dlib's
// constructor would choose another anchor, so the rebuilt predictor would not be the file's).
// (Not every offset has a pixel: 1 + -0.1f is no float, so a file's deltas must come from
// pixels, as dlib's trainer makes them.)
std::string tiny_predictor(bool nearest_anchors) {
  dlib::matrix<float, 0, 1> initial(4);
  initial = 0, 0, 1, 0;
  dlib::impl::regression_tree tree;
  tree.splits = {dlib::impl::split_feature{0, 1, 0.5f}};
  tree.leaf_values.resize(2);
  tree.leaf_values[0] = dlib::uniform_matrix<float>(4, 1, 0.25f);
  tree.leaf_values[1] = dlib::uniform_matrix<float>(4, 1, -0.125f);
  const std::vector<std::vector<dlib::impl::regression_tree>> forests = {{tree}};
  // The feature pixels encoded as dlib's trainer encodes them (nearest part, offset).
  const std::vector<dlib::vector<float, 2>> pixels = {{0.1f, 0.2f}, {0.9f, 0.3f}};
  std::vector<std::vector<unsigned long>> anchors(1);
  std::vector<std::vector<dlib::vector<float, 2>>> deltas(1);
  dlib::impl::create_shape_relative_encoding(initial, pixels, anchors[0], deltas[0]);
  if (!nearest_anchors) {  // pixel 0 anchored at part 1, which is not its nearest
    anchors[0][0] = 1;
    deltas[0][0] = pixels[0] - dlib::impl::location(initial, 1);
  }
  std::ostringstream out;
  dlib::serialize(int(1), out);
  dlib::serialize(initial, out);
  dlib::serialize(forests, out);
  dlib::serialize(anchors, out);
  dlib::serialize(deltas, out);
  return out.str();
}

TEST(Detect, ThePredictorReaderRebuildsOnlyWhatRoundTrips) {
  const std::string good = tiny_predictor(true), bad = tiny_predictor(false);
  dlib::shape_predictor fast, slow;
  ASSERT_TRUE(frontend::read_shape_predictor(good, fast));
  std::istringstream in(good);
  dlib::deserialize(slow, in);
  std::ostringstream a;
  dlib::serialize(fast, a);
  EXPECT_TRUE(a.str() == good);
  EXPECT_EQ(fast.num_parts(), 2u);
  dlib::shape_predictor untouched;
  EXPECT_FALSE(frontend::read_shape_predictor(bad, untouched));
  EXPECT_EQ(untouched.num_parts(), 0u);
}

TEST(Detect, FindsOneFaceWith68PointsInEachDebianPortrait) {
  AUFACE_REQUIRE_PORTRAITS();
  if (!have_landmark_model()) GTEST_SKIP() << "no dlib landmark model (libdlib-data)";
  frontend::FaceDetector det;
  for (const char* name : {"astronaut.png", "grace_hopper.jpg"}) {
    const io::Image img = io::read_image_rgb(portraits_dir() + "/" + name);
    const auto faces = det.detect(img);
    ASSERT_EQ(faces.size(), 1u) << name;
    const auto& f = faces[0];
    ASSERT_EQ(f.landmarks.size(), 136u);
    const float w = f.x1 - f.x0, h = f.y1 - f.y0;
    EXPECT_GT(w, 60) << name;
    for (int i = 0; i < 68; ++i) {  // dlib's box is tight: the jaw may leave it by a little
      EXPECT_GT(f.landmarks[2 * i], f.x0 - 0.15f * w) << name << " point " << i;
      EXPECT_LT(f.landmarks[2 * i], f.x1 + 0.15f * w) << name << " point " << i;
      EXPECT_GT(f.landmarks[2 * i + 1], f.y0 - 0.25f * h) << name << " point " << i;
      EXPECT_LT(f.landmarks[2 * i + 1], f.y1 + 0.15f * h) << name << " point " << i;
    }
    // Eyes above the nose tip above the mouth, left to right in image order.
    EXPECT_LT(f.landmarks[2 * 36 + 1], f.landmarks[2 * 30 + 1]) << name;
    EXPECT_LT(f.landmarks[2 * 30 + 1], f.landmarks[2 * 57 + 1]) << name;
    EXPECT_LT(f.landmarks[2 * 36], f.landmarks[2 * 45]) << name;
    EXPECT_GT(f.eye_distance(), 40.0f) << name;
  }
  const io::Image flat{300, 200, 3, std::vector<float>(300 * 200 * 3, 0.5f)};
  EXPECT_TRUE(det.detect(flat).empty());
}

// A render of known parameters, scaled and pasted off-centre into a larger image with a
// textured background: detection, alignment, the fit and the maps back recover the true
// landmarks in the large image's frame.
struct Pasted {
  io::Image photo;
  std::vector<float> landmarks;  // true, in the photo
  std::vector<float> shape;      // true mesh
};

Pasted pasted_render(vk::Context& ctx, const model::FaceModel& m, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  render::FaceParams gt = render::default_params(m, 224);
  for (size_t i = 0; i < gt.beta.size(); ++i) gt.beta[i] = (i < 20 ? 1.5f : 0.4f) * u(rng);
  gt.alpha[size_t(m.au_index(12))] = 0.7f;
  gt.alpha[size_t(m.au_index(2))] = 0.5f;
  gt.pose[1] = 0.3f;
  gt.pose[2] = 0.12f;
  ops::RasterOptions ro;
  ro.width = ro.height = 224;
  render::FaceRenderer r(ctx, m, 1, ro);
  r.render({gt});
  const io::Image face = r.image(0);
  const auto cov = r.coverage(0);
  Similarity place;  // 224 -> a 1.6x larger face at (380, 150) in a 640 x 480 photo
  place.a = 1.6 * std::cos(-0.1), place.b = 1.6 * std::sin(-0.1), place.tx = 330, place.ty = 60;
  Pasted p;
  p.photo = io::Image{640, 480, 3, std::vector<float>(640 * 480 * 3)};
  for (int64_t y = 0; y < 480; ++y)
    for (int64_t x = 0; x < 640; ++x)
      for (int c = 0; c < 3; ++c)  // a smooth coloured background with stripes
        p.photo.pixels[size_t(3 * (y * 640 + x) + c)] =
            0.3f + 0.2f * float(c) / 2 + 0.1f * std::sin(0.05f * float(x + 2 * y));
  const io::Image wf = frontend::warp(face, place, 640, 480, "triangle");
  const io::Image wc = frontend::warp(io::Image{224, 224, 1, cov}, place, 640, 480, "triangle");
  for (size_t i = 0; i < wc.pixels.size(); ++i)
    if (wc.pixels[i] > 1e-3f)
      for (int c = 0; c < 3; ++c)
        p.photo.pixels[3 * i + size_t(c)] =
            wf.pixels[3 * i + size_t(c)] + (1 - wc.pixels[i]) * p.photo.pixels[3 * i + size_t(c)];
  p.landmarks = place.map(r.landmarks_2d(0));
  p.shape = r.shape(0);
  return p;
}

double rms(const std::vector<float>& a, const std::vector<float>& b) {
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) se += double(a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(se / double(a.size() / 2));
}

TEST_F(FrontendTest, FitOfAnOffCentreFaceMapsBackToTheLargePhoto) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const Pasted p = pasted_render(ctx(), m, 21);
  // Alignment and back-mapping with the true landmarks: only the crop's resampling and the
  // fit stand between the result and the truth.
  const frontend::PreparedFace f = frontend::prepare_face(p.photo, p.landmarks, {});
  fit::FaceFitter fitter(ctx(), m, {f.crop}, {f.landmarks}, f.mask);
  fit::FitOptions o;
  o.landmark_sigma_px = 0.5f;  // exact landmarks (docs/fit.md): the identity and AU priors of their noise
  const auto rep = fitter.fit(o);
  const double err = rms(f.to_photo.map(fitter.renderer().landmarks_2d(0)), p.landmarks);
  const double mm = 10.0 * aligned_error(fitter.renderer().shape(0), p.shape);
  std::printf(
      "off-centre fit: landmark RMSE %.3f px in the 640x480 photo (%.3f px in the crop), vertex error %.3f mm\n", err,
      rep.landmark_rmse_px, mm);
  EXPECT_LT(err, 0.8);  // measured 0.36 px (0.59 at sigma 1.5 before the AU prior); the face is 1.6x the crop's scale
  EXPECT_LT(mm, 1.0);
  // Through dlib's detector: it finds the rendered face where it was pasted.
  if (have_landmark_model()) {
    frontend::FaceDetector det;
    const auto faces = det.detect(p.photo);
    ASSERT_EQ(faces.size(), 1u);
    // The jaw (0-16) differs by definition: dlib follows the silhouette, the model's
    // landmark vertices are fixed points on the 3D surface. The inner 51 points are compared.
    const std::vector<float> inner_dlib(faces[0].landmarks.begin() + 34, faces[0].landmarks.end()),
        inner_true(p.landmarks.begin() + 34, p.landmarks.end());
    const double all = rms(faces[0].landmarks, p.landmarks), inner = rms(inner_dlib, inner_true);
    std::printf("dlib on the pasted render: landmark RMSE %.2f px (inner 51 points %.2f px) against the model's\n", all,
                inner);
    frontend::DetectedFace truth;
    truth.landmarks = p.landmarks;
    EXPECT_LT(inner, 0.1 * truth.eye_distance());
  }
}

// An occluding patch over the face: with the skin mask the fit ignores it and the geometry
// error is smaller than without.
TEST_F(FrontendTest, SkinMaskKeepsAnOccluderOutOfTheFit) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  Pasted p = pasted_render(ctx(), m, 33);
  // A dark-green patch over the left eye and cheek (about 12 % of the face).
  const auto& lm = p.landmarks;
  const float x0 = lm[2 * 36] - 25, x1 = lm[2 * 39] + 10, y0 = lm[2 * 37 + 1] - 20, y1 = lm[2 * 31 + 1] + 20;
  for (int64_t y = int64_t(y0); y < int64_t(y1); ++y)
    for (int64_t x = int64_t(x0); x < int64_t(x1); ++x) {
      float* px = &p.photo.pixels[size_t(3 * (y * 640 + x))];
      px[0] = 0.1f, px[1] = 0.35f, px[2] = 0.15f;
    }
  double mm[2], photo[2];
  for (int with_mask = 0; with_mask < 2; ++with_mask) {
    frontend::PrepareOptions po;
    po.skin_mask = with_mask == 1;
    const frontend::PreparedFace f = frontend::prepare_face(p.photo, p.landmarks, po);
    fit::FaceFitter fitter(ctx(), m, {f.crop}, {f.landmarks}, f.mask);
    const auto rep = fitter.fit(fit::FitOptions{});
    mm[with_mask] = 10.0 * aligned_error(fitter.renderer().shape(0), p.shape);
    photo[with_mask] = rep.photo_loss;
  }
  std::printf("occluder: vertex error %.3f mm without the skin mask, %.3f mm with it (photometric loss %.4f / %.4f)\n",
              mm[0], mm[1], photo[0], photo[1]);
  EXPECT_LT(mm[1], mm[0]);
}

}  // namespace
}  // namespace auface::test
