#include "photo_input.h"

#include <filesystem>
#include <map>
#include <memory>

#include "error.h"
#include "io/landmarks.h"
#include "model/face_model.h"

namespace auface::cli {

namespace fs = std::filesystem;

std::vector<PhotoFaces> find_faces(const std::vector<std::string>& images, const FaceFinding& o) {
  if (!o.landmark_files.empty() && o.landmark_files.size() != images.size())
    throw InputError(std::to_string(images.size()) + " images but " + std::to_string(o.landmark_files.size()) +
                     " landmark files; give one per image, in order (or none, to detect the faces)");
  frontend::check_face_rule(o.face);
  std::unique_ptr<frontend::FaceDetector> detector;
  if (o.landmark_files.empty())
    detector = std::make_unique<frontend::FaceDetector>(o.landmark_model.empty() ? frontend::default_landmark_model()
                                                                                 : o.landmark_model);
  std::vector<PhotoFaces> out(images.size());
  for (size_t i = 0; i < images.size(); ++i) {
    PhotoFaces& p = out[i];
    p.path = images[i];
    try {
      p.photo = io::read_image_rgb(images[i]);
      if (!detector) {
        frontend::DetectedFace f;
        f.landmarks = io::read_landmarks(o.landmark_files[i], model::kLandmarks);
        p.faces.push_back(std::move(f));
        p.selected = {0};
        p.from_file = true;
      } else {
        p.faces = detector->detect(p.photo);
        p.selected = frontend::select_faces(p.faces.size(), o.face, images[i]);
      }
    } catch (const InputError& e) {
      p.error = e.what();
      p.faces.clear();
      p.selected.clear();
    }
  }
  return out;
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
