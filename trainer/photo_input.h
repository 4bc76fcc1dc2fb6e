#pragma once
// What `auface fit` and `auface landmarks` share: reading the photos, and finding each one's
// faces and 68 landmarks (from the user's landmark files, else dlib's detector), with the
// failures of a batch kept per image instead of stopping it.
#include <optional>
#include <string>
#include <vector>

#include "frontend/detect.h"
#include "io/image.h"
#include "io/video.h"

namespace auface::cli {

struct PhotoFaces {
  std::string path;
  io::Image photo;
  std::vector<frontend::DetectedFace> faces;  // largest first; one without a box for a landmark file
  std::vector<size_t> selected;               // which of `faces` to use (--face)
  bool from_file = false;                     // landmarks from --landmarks, not detected
  std::string error;                          // set when the image failed (nothing to use)
};

// How the inputs are read: which frames of a folder or video, and whether a truncated or
// partly corrupt image is used with a warning (what decoded; the rest is black or grey)
// instead of refused.
struct InputReading {
  io::FrameSelection frames;
  bool allow_truncated = false;
};

struct FaceFinding {
  std::vector<std::string> landmark_files;  // empty: detect; else one per image
  std::string face = "largest";             // largest | all | N
  std::string landmark_model;               // empty: frontend::default_landmark_model()
};

// The inputs as photos, in order: an image file is one photo, a folder of frames or a video
// file (io/video.h) one photo per kept frame (named "<video>#<frame>" for videos). A photo
// that cannot be read keeps its error; the others still run.
// A truncated image read under allow_truncated prints "auface: warning: ..." naming it.
std::vector<PhotoFaces> load_photos(const std::vector<std::string>& inputs, const InputReading& reading);
// Each loaded photo's faces and 68 landmarks. Bad options (a landmark-file count that does
// not match the photos, an unknown --face rule, a missing landmark model) throw InputError;
// a photo with no face is recorded in its entry's `error` and the others still run.
void find_faces(std::vector<PhotoFaces>& photos, const FaceFinding& o);

// "file name stem", made unique within a batch by appending "_<index>" where stems repeat.
std::vector<std::string> unique_stems(const std::vector<std::string>& paths);

}  // namespace auface::cli
