#pragma once
// What `auface fit` and `auface reconstruct` share around their estimate: the photos' faces
// prepared as aligned crops (frontend/prepare.h), and every output written from the per-face
// parameters in the crop frame and a renderer holding their render: params.json, aus.csv,
// identity.json (shared identity), and per face mesh_N.obj, overlay_N.png, shape_N.png,
// mask_N.png, landmarks_N.pts (docs/frontend.md lists them).
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "au/detect.h"
#include "frontend/prepare.h"
#include "model/face_model.h"
#include "ops/au_losses.h"
#include "render/face_renderer.h"
#include "results/photo_input.h"
#include "vk/context.h"

namespace auface::results {

// One face to estimate: where it came from and, once prepared, its crop.
struct Job {
  size_t image;
  int face_id;
  const frontend::DetectedFace* detection;  // nullptr for a landmark file
  frontend::PreparedFace face;              // empty until prepare_jobs
};

struct PreparedInputs {
  std::vector<PhotoFaces> photos;
  std::vector<Job> jobs;                   // every usable face, in photo order
  std::vector<size_t> failed;              // photos with an error (printed)
  bool several_in_one = false;             // some photo gave more than one face (different people)
  bool streamed = false;                   // the scan let the photos' pixels go (read again per window)
  std::unique_ptr<io::VideoReader> video;  // the video read again per window, kept open between windows
  double seconds = 0;                      // finding and preparing the faces
};

// Faces and landmarks of the inputs (photo_input.h), read one photo at a time, and the jobs
// planned (one per selected face, not prepared yet). Once more than keep_pixels photos have
// been read, every photo's pixels are released after its detection (reload_pixels reads
// them again when their window comes), so a long video never sits in memory. Failed photos
// are printed; InputError when no photo has a face.
PreparedInputs scan_inputs(const std::vector<std::string>& inputs, const InputReading& reading, FaceFinder& finder,
                           size_t keep_pixels, const char* command);
// Crops the jobs `which` (indices into in.jobs; their photos' pixels read again if released).
// A photo that fails (e.g. degenerate landmarks) is printed, gets its error, joins in.failed,
// and its jobs are left out of the returned list (the prepared ones, in order).
std::vector<size_t> prepare_jobs(PreparedInputs& in, const std::vector<size_t>& which, const InputReading& reading,
                                 const frontend::PrepareOptions& prep, const char* command);
// Windows of consecutive photos holding at most `window` faces (a photo's faces are never
// split; a photo with more faces than that is a window of its own), as job indices.
std::vector<std::vector<size_t>> photo_windows(const PreparedInputs& in, int64_t window);
// The next window's jobs prepared (prepare_jobs) after the window before (`loaded`, replaced
// by this one's prepared jobs) let go of its crops and, when in.streamed, of its pixels.
std::vector<size_t> next_window(PreparedInputs& in, std::vector<size_t>& loaded, const std::vector<size_t>& jobs,
                                const InputReading& reading, const frontend::PrepareOptions& prep, const char* command);
// The camera of the fit: "weak" (the paper's weak perspective, Eq. 11; the default) or
// "pinhole" (docs/fit.md has the measurements of both). A pinhole's focal length (35 mm
// equivalent, on the diagonal) is focal_35mm, else the photo's EXIF, with the principal point
// at the photo's centre. Without either the photo has most likely been cropped, so neither its
// size nor its centre says anything of the lens: the face is put on the optical axis,
// kStartDistanceMm from the camera (perspective depends on the distance alone), and the fit
// may refine that distance (FitOptions::focal_log_sigma).
struct CameraChoice {
  std::string model;      // empty: pinhole with focal_35mm, else weak
  double focal_35mm = 0;  // 0: from the photo
  std::string resolved() const { return !model.empty() ? model : focal_35mm > 0 ? "pinhole" : "weak"; }
};
inline constexpr double kStartDistanceMm = 1500;
struct JobCameras {
  std::vector<std::vector<float>> cameras;  // per job, in its crop's frame (FaceParams::camera; empty = weak)
  std::vector<std::string> source;          // per job: "option", "exif", "distance" or "weak"
};
// The cameras of the prepared jobs `which` (indices into in.jobs). InputError for an unknown
// model or a focal length that is not positive (check_camera_choice, before any work).
void check_camera_choice(const CameraChoice& c);
JobCameras job_cameras(const PreparedInputs& in, const std::vector<size_t>& which, const CameraChoice& c,
                       const model::FaceModel& m);

struct WrittenResults {
  nlohmann::json faces, failures;  // per face and per failed photo, for report.json
  nlohmann::json neutral;          // the person's neutral used (au::person_neutral), or why none
  double landmark_rmse_px = 0;     // estimate against the input landmarks, in the photo's frame
  size_t undecodable_frames = 0;   // video frames that did not decode (their rows have success 0)
  // ", N video frame(s) did not decode" for the closing line, or nothing.
  std::string undecodable_note() const;
};

// The AU intensities of many faces of one person are reported from that person's neutral
// expression (au::person_neutral: a low quantile of each AU over the faces), so that what a
// face shows at rest, and what the fit puts into the AUs for the person's own features, read 0;
// the fitted alpha stays in aus.csv's _raw columns. It needs one person's faces (a shared
// identity, or one_person) and at least min_faces of them (a quantile of a few faces is no
// estimate of a neutral).
struct NeutralOptions {
  bool enabled = true;
  double quantile = 0.1;
  size_t min_faces = 10;
  bool one_person = false;  // the faces are one person's without a shared identity (reconstruct of a clip)
};

// The outputs, written as the estimates come (a window of a sequence at a time): per face the
// files numbered on from the faces before; at the end the run's files.
class ResultsWriter {
 public:
  ResultsWriter(vk::Context& ctx, const model::FaceModel& m, std::filesystem::path dir, const ops::AuProbability& f);
  // jobs (indices into in.jobs, prepared), their estimates in the crop frame and rr: their
  // render (batch = jobs), recorded and run. Their photos' pixels must be loaded.
  void add(const PreparedInputs& in, const std::vector<size_t>& jobs, const std::vector<render::FaceParams>& estimates,
           render::FaceRenderer& rr);
  // aus.csv (faces, then failed photos), params.json, and with `subject` identity.json (its
  // beta and eta: the shared identity of a sequence; and the person's neutral, NeutralOptions,
  // for a subject's faces or, with neutral.one_person, for all the faces).
  WrittenResults finish(const PreparedInputs& in, const render::FaceParams* subject, bool eta_fitted,
                        const NeutralOptions& neutral = {});
  size_t faces() const { return faces_.size(); }
  // What it holds of the faces [first, first + count) written so far (their rows, alpha,
  // params.json and report entries), to be appended, in order, to a writer of the same folder
  // when a run goes on from there (InputError when `state` is not one).
  nlohmann::json state(size_t first, size_t count) const;
  void restore(const nlohmann::json& state);
  double landmark_se() const { return se_photo_; }  // the landmark errors' sum of squares so far
  void set_landmark_se(double se) { se_photo_ = se; }

 private:
  void write_face(const PreparedInputs& in, const Job& j, size_t b, const render::FaceParams& estimate,
                  render::FaceRenderer& rr, render::FaceRenderer& picture, render::FaceRenderer& shaper, double zoom);
  vk::Context& ctx_;
  const model::FaceModel& m_;
  std::filesystem::path dir_;
  ops::AuProbability f_;
  model::FaceModel grey_;  // the model with a uniform grey albedo (the shape pictures)
  Tensor grey_albedo_;     // its mean albedo on the device
  struct AuRow {
    size_t image;  // in the photos (rows are written in photo order)
    au::CsvKey key;
  };
  std::vector<AuRow> au_rows_;                // each face's aus.csv row, written once the neutral is known
  std::vector<std::vector<float>> au_alpha_;  // and its fitted alpha
  std::vector<std::string> params_;           // each face's params.json entry, serialised
  nlohmann::json faces_ = nlohmann::json::array();
  double se_photo_ = 0;
};

}  // namespace auface::results
