#pragma once
// Face detection and 68 landmarks on photos, through dlib (Debian's libdlib-dev): the HOG
// frontal face detector finds faces, the ensemble-of-regression-trees shape predictor
// (libdlib-data's shape_predictor_68_face_landmarks.dat) places the 68 iBUG points.
//
// Coordinates: dlib puts pixel centres on integers; auface's image space puts them at +0.5
// (docs/render.md), so every dlib point and box corner is returned shifted by +0.5.
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "io/image.h"

namespace auface::frontend {

struct DetectedFace {
  float x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // detection box, continuous pixels
  double score = 0;                      // the HOG detector's confidence (> 0: a face)
  std::vector<float> landmarks;          // [68, 2], continuous pixels, iBUG order
  float eye_distance() const;            // outer_eye_distance(landmarks)
};

// The landmark model auface uses: $AUFACE_LANDMARK_MODEL, else Debian's libdlib-data path.
std::string default_landmark_model();

// A HOG score under this is a weak detection, listed after the confident ones: the faces of
// the Debian portraits and of the Blender renders score 0.8-1.9, the one false detection seen
// (the mission patch on the astronaut's suit, in a zoomed video frame) 0.08, and it was the
// larger box.
inline constexpr double kWeakDetection = 0.3;

// Intersection over union of two detection boxes (0 when apart).
float box_overlap(const DetectedFace& a, const DetectedFace& b);
// The detector's order: confident faces by box area, largest first, then the weak ones so.
void order_faces(std::vector<DetectedFace>& faces);
// The face of a frame that continues `previous` (the face chosen in the frame before): the one
// overlapping it most, if that overlap is at least kFollowOverlap; else `fallback`.
inline constexpr float kFollowOverlap = 0.3f;
size_t follow_face(const std::vector<DetectedFace>& faces, const DetectedFace& previous, size_t fallback);

// dlib's HOG frontal face detector as dlib serialises it, embedded at build time
// (frontend/hog_export.cpp): FaceDetector deserialises it in milliseconds, where dlib's own
// get_frontal_face_detector() decodes a compressed copy (0.3-0.6 s).
std::string_view embedded_face_detector();

class FaceDetector {
 public:
  // Loads the shape predictor; InputError naming the file and the fix when it is missing
  // or not a dlib shape predictor.
  explicit FaceDetector(const std::string& landmark_model = default_landmark_model());
  ~FaceDetector();
  FaceDetector(const FaceDetector&) = delete;
  FaceDetector& operator=(const FaceDetector&) = delete;

  // Every face found, largest box first, except that weak detections (score under
  // kWeakDetection) come after the others. Images whose longer side exceeds 1600 px are
  // searched at a reduced size (the landmarks are placed at full size); if nothing is found
  // in an image under 1000 px, it is searched again at twice its size (faces down to about
  // 40 px). Empty when there is no face.
  std::vector<DetectedFace> detect(const io::Image& img);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Which detected faces to use: "largest" (the first), "all", or a 0-based index into the
// detector's list (largest first). InputError for anything else or an index past the faces found.
std::vector<size_t> select_faces(size_t found, const std::string& which, const std::string& image);
// InputError unless `which` is a rule select_faces() understands.
void check_face_rule(const std::string& which);

}  // namespace auface::frontend
