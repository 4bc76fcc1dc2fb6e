#pragma once
// What `auface fit` and `auface landmarks` share: reading the photos, and finding each one's
// faces and 68 landmarks (from the user's landmark files, else dlib's detector), with the
// failures of a batch kept per image instead of stopping it.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "frontend/detect.h"
#include "io/image.h"
#include "io/video.h"

namespace auface::results {

struct PhotoFaces {
  std::string path;          // its name: the file, or "<video>#<frame>"
  std::string file;          // the file it is read from
  std::string input;         // the input it came from (the photo, the folder of frames, the video)
  int frame = -1;            // its frame in a video (-1: a still)
  double timestamp = -1;     // its time in the video, seconds (-1: a still)
  bool undecodable = false;  // a video frame that could not be decoded (error says why)
  io::Image photo;           // pixels may be released after detection (size kept) and read again (reload_pixels)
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
// file (io/video.h) one photo per kept frame (named "<video>#<frame>" for videos, with its
// time). A photo that cannot be read keeps its error, and so does a video frame that does not
// decode (undecodable); the others still run. for_each_photo hands them over
// one at a time as they are read (a video is never held whole); load_photos keeps them all.
// A truncated image read under allow_truncated prints "auface: warning: ..." naming it.
void for_each_photo(const std::vector<std::string>& inputs, const InputReading& reading,
                    const std::function<void(PhotoFaces&&)>& visit);
std::vector<PhotoFaces> load_photos(const std::vector<std::string>& inputs, const InputReading& reading);

// Finds each photo's faces and 68 landmarks, photo by photo: from the landmark files (the
// i-th photo read gets the i-th file) or dlib's detector (loaded once). Within a frame folder
// or video, --face largest follows the face: a frame takes the detection overlapping the
// previous frame's face most (frontend::follow_face), and the largest only when none does
// (or on the first frame). Bad options (an
// unknown --face rule, a missing landmark model) throw InputError from the constructor; a
// photo with no face is recorded in its `error` and the others still run. check_count, once
// every photo was seen, refuses a landmark-file count that does not match the photos.
class FaceFinder {
 public:
  explicit FaceFinder(const FaceFinding& o);
  ~FaceFinder();
  void find(PhotoFaces& p);
  void check_count() const;

 private:
  FaceFinding o_;
  std::unique_ptr<frontend::FaceDetector> detector_;
  size_t seen_ = 0;
  std::string last_input_;            // the input of the previous photo with a face
  frontend::DetectedFace last_face_;  // its face (box)
};
// Every photo's faces (FaceFinder over the list).
void find_faces(std::vector<PhotoFaces>& photos, const FaceFinding& o);

// Pixels: released to hold only a window of a long sequence, read again from the photo's
// file or video when its window comes (InputError naming the file when it no longer reads,
// or reads at another size). `video` is the video reader kept open from one call to the next
// (the windows come in order, so a video is read on, not from its start, for each).
void release_pixels(PhotoFaces& p);
void reload_pixels(std::vector<PhotoFaces>& photos, const std::vector<size_t>& which, const InputReading& reading,
                   std::unique_ptr<io::VideoReader>& video);

// "file name stem", made unique within a batch by appending "_<index>" where stems repeat.
std::vector<std::string> unique_stems(const std::vector<std::string>& paths);

}  // namespace auface::results
