#include "results/photo_input.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "error.h"
#include "io/atomic_file.h"
#include "io/landmarks.h"
#include "model/face_model.h"

namespace auface::results {

namespace fs = std::filesystem;

namespace {
std::string seconds_text(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", t);
  return buf;
}

// A video's kept frames, decoded in order; a frame that does not decode is handed over with
// its error (its row says so) and the rest still come.
void read_video(const std::string& f, const io::FrameSelection& frames,
                const std::function<void(PhotoFaces&&)>& visit) {
  io::check_frame_selection(frames);
  io::VideoReader video(f);
  int kept = 0;
  io::Image picture;
  io::VideoFrame vf;
  for (int i = 0; frames.max_frames == 0 || kept < frames.max_frames; ++i) {
    const bool wanted = i % frames.every == 0;
    if (!video.next(picture, vf, wanted)) break;
    if (!wanted) continue;
    PhotoFaces p;
    p.path = f + "#" + std::to_string(i);
    p.file = p.input = f;
    p.frame = i;
    p.timestamp = vf.timestamp;
    if (vf.ok) {
      p.photo = std::move(picture);
    } else {
      p.undecodable = true;
      p.error = "frame " + std::to_string(i) + " (at " + seconds_text(vf.timestamp) + " s) of video '" + f +
                "' could not be decoded: " + vf.problem + "; skipped";
    }
    ++kept;
    visit(std::move(p));
  }
  if (kept == 0) throw InputError("video '" + f + "' holds no frame");
}
}  // namespace

void for_each_photo(const std::vector<std::string>& inputs, const InputReading& reading,
                    const std::function<void(PhotoFaces&&)>& visit) {
  const io::FrameSelection& frames = reading.frames;
  auto failed = [&](const std::string& name, const std::string& file, const InputError& e) {
    PhotoFaces p;
    p.path = name;
    p.file = p.input = file;
    p.error = e.what();
    visit(std::move(p));
  };
  for (const std::string& in : inputs) {
    const bool folder = io::is_folder(in);
    std::vector<std::string> files;
    try {
      files = folder ? io::frame_files(in, frames) : std::vector<std::string>{in};
    } catch (const InputError& e) {
      failed(in, in, e);
      continue;
    }
    for (const std::string& f : files) {
      if (!folder && io::is_video_file(f)) {
        try {
          read_video(f, frames, visit);
        } catch (const InputError& e) { failed(f, f, e); }
        continue;
      }
      try {
        std::string damage;
        PhotoFaces p;
        p.photo = io::read_image_rgb(f, reading.allow_truncated ? &damage : nullptr);
        p.path = p.file = f;
        p.input = in;
        if (!damage.empty()) std::cerr << "auface: warning: " << damage << "\n";
        visit(std::move(p));
      } catch (const InputError& e) { failed(f, f, e); }
    }
  }
}

std::vector<PhotoFaces> load_photos(const std::vector<std::string>& inputs, const InputReading& reading) {
  std::vector<PhotoFaces> out;
  for_each_photo(inputs, reading, [&](PhotoFaces&& p) { out.push_back(std::move(p)); });
  return out;
}

FaceFinder::FaceFinder(const FaceFinding& o) : o_(o) {
  frontend::check_face_rule(o.face);
  if (o.landmark_files.empty())
    detector_ = std::make_unique<frontend::FaceDetector>(o.landmark_model.empty() ? frontend::default_landmark_model()
                                                                                  : o.landmark_model);
}

FaceFinder::~FaceFinder() = default;

// Landmarks given for a photo must be of it, in its pixels: at least half of them inside it
// (a face may reach past the border). Points scaled, shifted or negated far off the photo
// would otherwise make the crop warp a huge region or fit nothing (issue 38, item 2).
static void check_landmarks_in_photo(const std::vector<float>& lm, const PhotoFaces& p, const std::string& file) {
  const double w = double(p.photo.width), h = double(p.photo.height);
  if (!(w > 0 && h > 0)) return;
  const size_t points = lm.size() / 2;
  size_t inside = 0;
  for (size_t k = 0; k < points; ++k)
    inside += lm[2 * k] >= -0.5 && lm[2 * k] <= w - 0.5 && lm[2 * k + 1] >= -0.5 && lm[2 * k + 1] <= h - 0.5;
  if (2 * inside < points)
    throw InputError("the landmarks in '" + file + "' lie outside '" + p.path + "' (" + std::to_string(p.photo.width) +
                     " x " + std::to_string(p.photo.height) + " px): " + std::to_string(inside) + " of " +
                     std::to_string(points) +
                     " points inside; give landmarks of this photo, in its pixels (x right, y down)");
}

void FaceFinder::find(PhotoFaces& p) {
  const size_t i = seen_++;
  if (!p.error.empty()) return;
  try {
    if (!detector_) {
      if (i >= o_.landmark_files.size()) return;  // check_count reports it
      frontend::DetectedFace f;
      f.landmarks = io::read_landmarks(o_.landmark_files[i], model::kLandmarks);
      check_landmarks_in_photo(f.landmarks, p, o_.landmark_files[i]);
      p.faces.push_back(std::move(f));
      p.selected = {0};
      p.from_file = true;
    } else {
      p.faces = detector_->detect(p.photo);
      p.selected = frontend::select_faces(p.faces.size(), o_.face, p.path);
      const bool frame = p.frame >= 0 || p.input != p.file;  // of a video or a folder of frames
      if (o_.face == "largest" && frame && p.input == last_input_)
        p.selected = {frontend::follow_face(p.faces, last_face_, p.selected[0])};
      last_input_ = p.input;
      last_face_ = p.faces[p.selected[0]];
    }
  } catch (const InputError& e) {
    p.error = e.what();
    p.faces.clear();
    p.selected.clear();
  }
}

namespace {
void check_landmark_files(size_t images, const FaceFinding& o) {
  if (!o.landmark_files.empty() && o.landmark_files.size() != images)
    throw InputError(std::to_string(images) + " images but " + std::to_string(o.landmark_files.size()) +
                     " landmark files; give one per image, in order (or none, to detect the faces)");
}
}  // namespace

void FaceFinder::check_count() const { check_landmark_files(seen_, o_); }

void find_faces(std::vector<PhotoFaces>& photos, const FaceFinding& o) {
  check_landmark_files(photos.size(), o);
  FaceFinder finder(o);
  for (PhotoFaces& p : photos) finder.find(p);
}

void release_pixels(PhotoFaces& p) { std::vector<float>().swap(p.photo.pixels); }

void reload_pixels(std::vector<PhotoFaces>& photos, const std::vector<size_t>& which, const InputReading& reading,
                   std::unique_ptr<io::VideoReader>& video) {
  for (size_t i : which) {
    PhotoFaces& p = photos[i];
    if (!p.photo.pixels.empty() || !p.error.empty()) continue;
    io::Image img;
    if (p.frame >= 0) {
      if (!video || video->path() != p.file) video = std::make_unique<io::VideoReader>(p.file);
      io::VideoFrame vf;
      if (!video->read(p.frame, img, vf) || !vf.ok)
        throw InputError("frame " + std::to_string(p.frame) + " of video '" + p.file +
                         "' could not be read again (did the file change during the run?)");
    } else {
      std::string damage;  // warned of at the first read
      img = io::read_image_rgb(p.file, reading.allow_truncated ? &damage : nullptr);
    }
    if (img.width != p.photo.width || img.height != p.photo.height)
      throw InputError("'" + p.path + "' reads at another size than before (did the file change during the run?)");
    p.photo.pixels = std::move(img.pixels);
  }
}

std::vector<std::string> unique_stems(const std::vector<std::string>& paths) {
  std::map<std::string, int> count;
  for (const auto& p : paths) ++count[fs::path(p).stem().string()];
  std::vector<std::string> r;
  for (size_t i = 0; i < paths.size(); ++i) {
    const std::string s = fs::path(paths[i]).stem().string();
    r.push_back(count[s] > 1 ? s + "_" + std::to_string(i) : s);
  }
  return r;
}

}  // namespace auface::results
