#include "trainer/photo_input.h"

#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "error.h"
#include "io/atomic_file.h"
#include "io/landmarks.h"
#include "model/face_model.h"
#include "trainer/cli.h"

namespace auface::cli {

namespace fs = std::filesystem;

void add_input_options(CLI::App& app, InputReading& r, const std::string& max_frames_help) {
  app.add_option("--every", r.frames.every, "Keep one frame in K of a folder or video")->check(positive());
  app.add_option("--max-frames", r.frames.max_frames, max_frames_help)->check(non_negative());
  app.add_flag("--allow-truncated", r.allow_truncated,
               "Use a truncated or partly corrupt image (what decoded) with a warning, instead of refusing it");
}

std::vector<PhotoFaces> load_photos(const std::vector<std::string>& inputs, const InputReading& reading) {
  const io::FrameSelection& frames = reading.frames;
  std::vector<PhotoFaces> out;
  auto failed = [&](const std::string& name, const InputError& e) {
    PhotoFaces p;
    p.path = name;
    p.error = e.what();
    out.push_back(std::move(p));
  };
  auto add = [&](const std::string& name, io::Image img) {
    PhotoFaces p;
    p.path = name;
    p.photo = std::move(img);
    out.push_back(std::move(p));
  };
  for (const std::string& in : inputs) {
    const bool folder = io::is_folder(in);
    const std::vector<std::string> files = folder ? io::frame_files(in, frames) : std::vector<std::string>{in};
    for (const std::string& f : files) {
      try {
        if (!folder && io::is_video_file(f)) {
          for (io::Frame& fr : io::read_video_frames(f, frames))
            add(f + "#" + std::to_string(fr.index), std::move(fr.image));
        } else {
          std::string damage;
          add(f, io::read_image_rgb(f, reading.allow_truncated ? &damage : nullptr));
          if (!damage.empty()) std::cerr << "auface: warning: " << damage << "\n";
        }
      } catch (const InputError& e) { failed(f, e); }
    }
  }
  return out;
}

void find_faces(std::vector<PhotoFaces>& photos, const FaceFinding& o) {
  if (!o.landmark_files.empty() && o.landmark_files.size() != photos.size())
    throw InputError(std::to_string(photos.size()) + " images but " + std::to_string(o.landmark_files.size()) +
                     " landmark files; give one per image, in order (or none, to detect the faces)");
  frontend::check_face_rule(o.face);
  std::unique_ptr<frontend::FaceDetector> detector;
  if (o.landmark_files.empty())
    detector = std::make_unique<frontend::FaceDetector>(o.landmark_model.empty() ? frontend::default_landmark_model()
                                                                                 : o.landmark_model);
  for (size_t i = 0; i < photos.size(); ++i) {
    PhotoFaces& p = photos[i];
    if (!p.error.empty()) continue;
    try {
      if (!detector) {
        frontend::DetectedFace f;
        f.landmarks = io::read_landmarks(o.landmark_files[i], model::kLandmarks);
        p.faces.push_back(std::move(f));
        p.selected = {0};
        p.from_file = true;
      } else {
        p.faces = detector->detect(p.photo);
        p.selected = frontend::select_faces(p.faces.size(), o.face, p.path);
      }
    } catch (const InputError& e) {
      p.error = e.what();
      p.faces.clear();
      p.selected.clear();
    }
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

}  // namespace auface::cli
