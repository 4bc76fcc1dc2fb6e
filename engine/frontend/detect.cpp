#include "frontend/detect.h"
#include "frontend/predictor_io.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <istream>
#include <streambuf>

#include "error.h"
#include "frontend/align.h"
#include "io/atomic_file.h"

// dlib's frontal face detector as its dlib serialisation, embedded at build time
// (frontend/hog_export.cpp, generated/hog_detector.cpp).
extern const unsigned char auface_hog_detector[];
extern const size_t auface_hog_detector_bytes;

namespace auface::frontend {

namespace fs = std::filesystem;

namespace {

constexpr const char* kDebianModel = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
constexpr int64_t kMaxSearchSide = 1600;  // larger photos are searched downscaled
constexpr int64_t kUpsampleBelow = 1000;  // smaller photos with no face are searched at 2x

// Rec. 601 luma of the stored (sRGB-encoded) values, 8 bits: what dlib's HOG and trees see.
dlib::array2d<unsigned char> grey(const io::Image& img) {
  dlib::array2d<unsigned char> g(long(img.height), long(img.width));
  for (int64_t y = 0; y < img.height; ++y)
    for (int64_t x = 0; x < img.width; ++x) {
      const float* p = &img.pixels[size_t(3 * (y * img.width + x))];
      const float l = 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2];
      g[long(y)][long(x)] = static_cast<unsigned char>(std::clamp(std::lround(255.0f * l), 0L, 255L));
    }
  return g;
}

// The shape predictor on a box given as continuous edges [x0, x1) x [y0, y1); the points in
// auface's convention (dlib's integer pixel centres + 0.5).
std::vector<float> place_landmarks(const dlib::shape_predictor& sp, const dlib::array2d<unsigned char>& g,
                                   const DetectedFace& box) {
  const dlib::rectangle r(std::lround(box.x0), std::lround(box.y0), std::lround(box.x1) - 1, std::lround(box.y1) - 1);
  const dlib::full_object_detection shape = sp(g, r);
  std::vector<float> xy(2 * shape.num_parts());
  for (unsigned long i = 0; i < shape.num_parts(); ++i) {
    xy[2 * i] = float(shape.part(i).x()) + 0.5f;
    xy[2 * i + 1] = float(shape.part(i).y()) + 0.5f;
  }
  return xy;
}

// An istream over bytes in memory.
class MemoryStream : public std::istream {
 public:
  MemoryStream(const char* data, size_t size) : std::istream(&buf_), buf_(data, size) {}

 private:
  struct Buf : std::streambuf {
    Buf(const char* data, size_t size) {
      char* p = const_cast<char*>(data);  // read only: nothing is ever put back into it
      setg(p, p, p + size);
    }
  } buf_;
};

}  // namespace

std::string_view embedded_face_detector() {
  return {reinterpret_cast<const char*>(auface_hog_detector), auface_hog_detector_bytes};
}

float DetectedFace::eye_distance() const { return outer_eye_distance(landmarks); }

std::string default_landmark_model() {
  const char* env = std::getenv("AUFACE_LANDMARK_MODEL");
  return env && *env ? env : kDebianModel;
}

struct FaceDetector::Impl {
  dlib::frontal_face_detector detector;
  dlib::shape_predictor predictor;
};

FaceDetector::FaceDetector(const std::string& path) : impl_(std::make_unique<Impl>()) {
  const std::string fix =
      " (install the Debian package libdlib-data, or give --landmark-model FILE / "
      "AUFACE_LANDMARK_MODEL: dlib's shape_predictor_68_face_landmarks.dat)";
  if (!io::is_file(path)) throw InputError("landmark model '" + path + "' not found" + fix);
  // The HOG detector, embedded uncompressed at build time, takes a few milliseconds.
  {
    const std::string_view d = embedded_face_detector();
    MemoryStream in(d.data(), d.size());
    dlib::deserialize(impl_->detector, in);
  }
  try {
    // Read whole, then decoded from memory (frontend/predictor_io.h: about 0.2 s of a core
    // against dlib's 0.45-0.6 s);
    // dlib's own reader takes what that decoder does not (and words the error).
    const std::string bytes = io::read_text_file(path, int64_t(1) << 30, "landmark model");
    if (!read_shape_predictor(bytes, impl_->predictor)) {
      MemoryStream in(bytes.data(), bytes.size());
      dlib::deserialize(impl_->predictor, in);
    }
  } catch (const InputError&) { throw; } catch (const std::exception& e) {
    throw InputError("landmark model '" + path + "' is not a dlib shape predictor: " + e.what() + fix);
  }
  if (impl_->predictor.num_parts() != 68)
    throw InputError("landmark model '" + path + "' places " + std::to_string(impl_->predictor.num_parts()) +
                     " points; auface needs the 68-point iBUG model" + fix);
}

FaceDetector::~FaceDetector() = default;

std::vector<DetectedFace> FaceDetector::detect(const io::Image& img) {
  if (img.width <= 0 || img.height <= 0 || img.channels != 3) throw InputError("detect: an RGB image is needed");
  const auto full = grey(img);
  // The search image: downscaled for big photos, upsampled when a small one shows nothing.
  const int64_t side = std::max(img.width, img.height);
  double scale = side > kMaxSearchSide ? double(kMaxSearchSide) / double(side) : 1.0;
  std::vector<dlib::rect_detection> found;
  {
    dlib::array2d<unsigned char> search;
    if (scale < 1.0) {
      search.set_size(std::lround(double(img.height) * scale), std::lround(double(img.width) * scale));
      dlib::resize_image(full, search, dlib::interpolate_bilinear());
    } else {
      dlib::assign_image(search, full);
    }
    impl_->detector(search, found);
    if (found.empty() && side < kUpsampleBelow) {
      dlib::pyramid_up(search);
      scale *= 2.0;
      impl_->detector(search, found);
    }
  }
  std::vector<DetectedFace> faces;
  for (const auto& d : found) {
    DetectedFace f;
    f.score = d.detection_confidence;
    // dlib's rectangle is inclusive on integer pixel indices; as continuous edges: [l, r + 1).
    f.x0 = float(double(d.rect.left()) / scale);
    f.y0 = float(double(d.rect.top()) / scale);
    f.x1 = float(double(d.rect.right() + 1) / scale);
    f.y1 = float(double(d.rect.bottom() + 1) / scale);
    f.landmarks = place_landmarks(impl_->predictor, full, f);
    faces.push_back(std::move(f));
  }
  order_faces(faces);
  return faces;
}

void order_faces(std::vector<DetectedFace>& faces) {
  std::stable_sort(faces.begin(), faces.end(), [](const DetectedFace& a, const DetectedFace& b) {
    const bool weak_a = a.score < kWeakDetection, weak_b = b.score < kWeakDetection;
    if (weak_a != weak_b) return weak_b;
    return (a.x1 - a.x0) * (a.y1 - a.y0) > (b.x1 - b.x0) * (b.y1 - b.y0);
  });
}

size_t follow_face(const std::vector<DetectedFace>& faces, const DetectedFace& previous, size_t fallback) {
  size_t best = fallback;
  float overlap = kFollowOverlap;
  for (size_t k = 0; k < faces.size(); ++k)
    if (const float o = box_overlap(faces[k], previous); o >= overlap) best = k, overlap = o;
  return best;
}

float box_overlap(const DetectedFace& a, const DetectedFace& b) {
  const float w = std::min(a.x1, b.x1) - std::max(a.x0, b.x0), h = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  if (w <= 0 || h <= 0) return 0;
  const float both = w * h, area_a = (a.x1 - a.x0) * (a.y1 - a.y0), area_b = (b.x1 - b.x0) * (b.y1 - b.y0);
  return both / (area_a + area_b - both);
}

void check_face_rule(const std::string& which) {
  if (which == "largest" || which == "all") return;
  char* end = nullptr;
  const long n = std::strtol(which.c_str(), &end, 10);
  if (which.empty() || *end != '\0' || n < 0)
    throw InputError("--face '" + which + "': use largest, all, or a face number (0 = the largest)");
}

std::vector<size_t> select_faces(size_t found, const std::string& which, const std::string& image) {
  check_face_rule(which);
  if (found == 0)
    throw InputError("no face found in '" + image +
                     "' (dlib's detector needs a roughly frontal face of at least "
                     "about 40 px; or give --landmarks FILE for this image)");
  if (which == "largest") return {0};
  if (which == "all") {
    std::vector<size_t> all(found);
    for (size_t i = 0; i < found; ++i) all[i] = i;
    return all;
  }
  const size_t n = size_t(std::strtol(which.c_str(), nullptr, 10));
  if (n >= found)
    throw InputError("--face " + which + ": '" + image + "' has " + std::to_string(found) +
                     " face(s) (numbered from 0, largest first)");
  return {n};
}

}  // namespace auface::frontend
