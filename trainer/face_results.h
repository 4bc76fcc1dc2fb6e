#pragma once
// What `auface fit` and `auface reconstruct` share around their estimate: the photos' faces
// prepared as aligned crops (frontend/prepare.h), and every output written from the per-face
// parameters in the crop frame and a renderer holding their render: params.json, aus.csv,
// identity.json (shared identity), and per face mesh_N.obj, overlay_N.png, shape_N.png,
// mask_N.png, landmarks_N.pts (docs/frontend.md lists them).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "frontend/prepare.h"
#include "model/face_model.h"
#include "ops/au_losses.h"
#include "render/face_renderer.h"
#include "trainer/photo_input.h"
#include "vk/context.h"

namespace auface::cli {

// One face to estimate: where it came from and its prepared crop.
struct Job {
  size_t image;
  int face_id;
  const frontend::DetectedFace* detection;  // nullptr for a landmark file
  frontend::PreparedFace face;
};

struct PreparedInputs {
  std::vector<PhotoFaces> photos;
  std::vector<Job> jobs;        // every usable face, in photo order
  std::vector<size_t> failed;   // photos with an error (printed)
  bool several_in_one = false;  // some photo gave more than one face (different people)
  double seconds = 0;           // finding and preparing the faces
};

// Faces and landmarks of the inputs (photo_input.h), then the aligned crops; a photo that fails
// is reported on stderr and skipped. InputError when no photo has a usable face.
PreparedInputs prepare_inputs(const std::vector<std::string>& inputs, const InputReading& reading,
                              const FaceFinding& find, const frontend::PrepareOptions& prep, const char* command);

struct WrittenResults {
  nlohmann::json faces, failures;  // per face and per failed photo, for report.json
  double landmark_rmse_px = 0;     // estimate against the input landmarks, in the photo's frame
};

// estimates: one per job in the crop frame; rr: their render (batch = jobs), recorded and run.
WrittenResults write_face_results(vk::Context& ctx, const model::FaceModel& m, const std::filesystem::path& dir,
                                  const PreparedInputs& in, const std::vector<render::FaceParams>& estimates,
                                  render::FaceRenderer& rr, const ops::AuProbability& f, bool shared_identity,
                                  bool eta_fitted);

}  // namespace auface::cli
