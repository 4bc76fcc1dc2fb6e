#pragma once
// What `auface fit` and `auface landmarks` share: reading the photos, and finding each one's
// faces and 68 landmarks (from the user's landmark files, else dlib's detector), with the
// failures of a batch kept per image instead of stopping it.
#include <optional>
#include <string>
#include <vector>

#include "frontend/detect.h"
#include "io/image.h"

namespace auface::cli {

struct PhotoFaces {
  std::string path;
  io::Image photo;
  std::vector<frontend::DetectedFace> faces;  // largest first; one without a box for a landmark file
  std::vector<size_t> selected;               // which of `faces` to use (--face)
  bool from_file = false;                     // landmarks from --landmarks, not detected
  std::string error;                          // set when the image failed (nothing to use)
};

struct FaceFinding {
  std::vector<std::string> landmark_files;  // empty: detect; else one per image
  std::string face = "largest";             // largest | all | N
  std::string landmark_model;               // empty: frontend::default_landmark_model()
};

// One entry per image, in order. Bad options (a landmark-file count that does not match, an
// unknown --face rule, a missing landmark model) throw InputError; a bad image or one with
// no face is recorded in its entry's `error` and the others still run.
std::vector<PhotoFaces> find_faces(const std::vector<std::string>& images, const FaceFinding& o);

// "file name stem", made unique within a batch by appending "_<index>" where stems repeat.
std::vector<std::string> unique_stems(const std::vector<std::string>& paths);

}  // namespace auface::cli
