// auface landmarks: face detection and 68 landmarks on photos, to check them on their own.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "error.h"
#include "frontend/draw.h"
#include "io/atomic_file.h"
#include "io/landmarks.h"
#include "io/output_folder.h"
#include "results/photo_input.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

struct LandmarksCommand {
  std::vector<std::string> images;
  std::string out;
  results::FaceFinding find;
  results::InputReading reading;
  bool overwrite = false;
};

int run_landmarks(const LandmarksCommand& o) {
  const auto t0 = std::chrono::steady_clock::now();
  io::OutputFolder out(o.out, o.overwrite, o.images, "landmarks");
  std::vector<results::PhotoFaces> found = results::load_photos(o.images, o.reading);
  results::find_faces(found, o.find);
  // Nothing usable (every photo failed): the output folder is left as it was, as fit leaves it.
  if (std::all_of(found.begin(), found.end(), [](const results::PhotoFaces& p) { return !p.error.empty(); })) {
    for (size_t i = 1; i < found.size(); ++i) std::fprintf(stderr, "auface: error: %s\n", found[i].error.c_str());
    throw InputError(found.size() == 1 ? found[0].error
                                       : found[0].error + " (and no other image had a face either; nothing written)");
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<std::string> names;
  for (const auto& p : found) names.push_back(p.path);
  const auto stems = results::unique_stems(names);
  const fs::path dir = out.path();
  nlohmann::json report = {
      {"images", nlohmann::json::array()}, {"failures", nlohmann::json::array()}, {"seconds", seconds}};
  for (size_t i = 0; i < found.size(); ++i) {
    const results::PhotoFaces& p = found[i];
    if (!p.error.empty()) {
      std::fprintf(stderr, "auface: error: %s\n", p.error.c_str());
      report["failures"].push_back({{"image", p.path}, {"error", p.error}});
      continue;
    }
    io::Image pic = p.photo;
    const float r = std::max(1.0f, float(std::max(pic.width, pic.height)) / 300.0f);
    nlohmann::json faces = nlohmann::json::array();
    for (size_t f = 0; f < p.faces.size(); ++f) {
      const auto& d = p.faces[f];
      const bool used = std::find(p.selected.begin(), p.selected.end(), f) != p.selected.end();
      const frontend::Rgb col = used ? frontend::Rgb{0.1f, 1.0f, 0.2f} : frontend::Rgb{1.0f, 0.9f, 0.1f};
      frontend::draw_box(pic, d.x0, d.y0, d.x1, d.y1, int(r), col);
      frontend::draw_points(pic, d.landmarks, r, col);
      std::string pts;
      if (used) {
        pts = stems[i] + (p.selected.size() > 1 ? "_" + std::to_string(f) : "") + ".pts";
        io::write_pts((dir / pts).string(), d.landmarks);
      }
      faces.push_back({{"face_id", f},
                       {"box", {d.x0, d.y0, d.x1, d.y1}},
                       {"score", d.score},
                       {"eye_distance_px", d.eye_distance()},
                       {"landmarks_file", pts}});
    }
    io::write_image((dir / (stems[i] + "_landmarks.png")).string(), pic);
    report["images"].push_back(
        {{"image", p.path}, {"width", p.photo.width}, {"height", p.photo.height}, {"faces", faces}});
    std::printf("%s: %zu face(s)\n", p.path.c_str(), p.faces.size());
  }
  io::write_json((dir / "detections.json").string(), report);
  out.commit();
  return report["failures"].empty() ? 0 : 2;
}

}  // namespace

void register_landmarks(CLI::App& app, Action& action) {
  auto o = std::make_shared<LandmarksCommand>();
  CLI::App* sub = app.add_subcommand(
      "landmarks", "Detect faces and their 68 landmarks (dlib): <stem>.pts and <stem>_landmarks.png per photo");
  sub->add_option("IMAGE", o->images, "Photos (any size; PNG, JPEG, TIFF, ...), folders of frames or video files")
      ->required();
  add_input_options(*sub, o->reading, "Stop a folder or video after this many kept frames (0: all)");
  sub->add_option("-o,--output", o->out, "Folder for the .pts files, the pictures and detections.json")->required();
  sub->add_flag("--overwrite", o->overwrite,
                "Replace an existing output folder that holds files auface did not write (auface's own are replaced "
                "whole anyway)");
  sub->add_option("--face", o->find.face, "Faces to write: largest, all, or a number (0 = the largest)");
  sub->add_option("--landmark-model", o->find.landmark_model,
                  "dlib 68-point shape predictor (default: $AUFACE_LANDMARK_MODEL, else libdlib-data's)");
  sub->callback([o, &action] { action = [o] { return run_landmarks(*o); }; });
}

}  // namespace auface::app
