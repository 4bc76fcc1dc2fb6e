// auface fit: analysis-by-synthesis fitting of the face model to photos. Each photo's faces
// are found (dlib) or read from --landmarks, aligned and cropped (frontend/), fitted together
// (photos of one person share the identity), and the results mapped back to each photo.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "au/detect.h"
#include "cli.h"
#include "error.h"
#include "frontend/draw.h"
#include "frontend/prepare.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/landmarks.h"
#include "io/output_folder.h"
#include "model/face_model.h"
#include "model/obj.h"
#include "ops/shade.h"
#include "trainer/face_results.h"
#include "trainer/fitter.h"
#include "vk/context.h"

namespace auface::cli {

namespace fs = std::filesystem;

namespace {

struct FitCommand {
  DeviceOptions dev;
  std::string model, out;
  std::vector<std::string> images;
  FaceFinding find;
  InputReading reading{{1, 100}};
  frontend::PrepareOptions prep;
  bool no_align = false, no_skin = false;
  train::FitOptions fit;
  CameraChoice camera;
  bool quiet = false, overwrite = false;
};

// The whole command once its options are parsed: faces found, fitted, every output written.
int run_fit(FitCommand& o) {
  if (o.model.empty()) {
    const char* env = std::getenv("AUFACE_MODEL");
    if (!env || !*env)
      throw InputError(
          "fit: no face model: give --model FILE or set AUFACE_MODEL (tools/setup.sh writes "
          "build/models/ict_narrow.h5)");
    o.model = env;
  }
  o.prep.align = !o.no_align;
  o.prep.skin_mask = !o.no_skin;
  if (o.fit.focal_log_sigma > 0 && o.camera.resolved() != "pinhole")
    throw InputError("fit: --focal-sigma refines a pinhole camera's focal length: add --camera pinhole");
  // The destination is checked first and written as one transaction (io/output_folder.h).
  std::vector<std::string> inputs = o.images;
  inputs.insert(inputs.end(), o.find.landmark_files.begin(), o.find.landmark_files.end());
  inputs.push_back(o.model);
  io::OutputFolder out(o.out, o.overwrite, inputs, "fit");
  const model::FaceModel m = model::load_model(o.model);

  // 1. Faces and landmarks, then the aligned crops. An image that fails is reported and skipped.
  const PreparedInputs in = prepare_inputs(o.images, o.reading, o.find, o.prep, "fit");
  const auto& jobs = in.jobs;
  // 2. The fit, all faces in one batch. Faces of one photo are different people.
  std::vector<io::Image> crops;
  std::vector<std::vector<float>> lms;
  std::vector<float> masks;
  for (const Job& j : jobs) {
    crops.push_back(j.face.crop);
    lms.push_back(j.face.landmarks);
    masks.insert(masks.end(), j.face.mask.begin(), j.face.mask.end());
  }
  o.fit.share_identity = !in.several_in_one;
  const JobCameras cams = job_cameras(in, o.camera, m);
  vk::Context ctx(context_options(o.dev));
  train::FaceFitter fitter(ctx, m, crops, lms, masks);
  fitter.set_cameras(cams.cameras);
  auto last = std::chrono::steady_clock::now();
  if (!o.quiet)
    o.fit.progress = [&](int step, int total, double loss) {
      const auto now = std::chrono::steady_clock::now();
      if (step == total || std::chrono::duration<double>(now - last).count() > 0.5) {
        std::fprintf(stderr, "\rfit: %zu face(s), step %d/%d  loss %.5f", crops.size(), step, total, loss);
        last = now;
      }
    };
  const train::FitReport rep = fitter.fit(o.fit);
  if (!o.quiet) std::fprintf(stderr, "\n");

  // 3. Every output, each written whole.
  const WrittenResults w = write_face_results(ctx, m, out.path(), in, rep.params, fitter.renderer(),
                                              o.fit.au_probability, o.fit.share_identity, o.fit.fit_eta);
  const double rmse = w.landmark_rmse_px;
  nlohmann::json terms = nlohmann::json::object();  // the last step's weighted loss terms
  for (int t = 0; t < train::kTerms; ++t) terms[train::term_name(train::Term(t))] = rep.final_terms[size_t(t)];
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& st : rep.stages)
    stages.push_back({{"name", st.name}, {"solver", st.solver}, {"steps", st.steps}, {"seconds", st.seconds}});
  const nlohmann::json report = {
      {"images", o.images},
      {"faces", w.faces},
      {"failures", w.failures},
      {"shared_identity", o.fit.share_identity && jobs.size() > 1},
      {"landmark_rmse_px", rmse},
      {"landmark_rmse_crop_px", rep.landmark_rmse_px},
      {"photometric_loss", rep.photo_loss},
      {"final_loss", rep.final_loss},
      {"final_terms", terms},
      {"steps", rep.steps},
      {"landmark_steps", o.fit.landmark_steps},
      {"photo_steps", o.fit.photo_steps},
      {"stages", stages},
      {"au_probability", {{"tau", o.fit.au_probability.tau}, {"epsilon", o.fit.au_probability.eps}}},
      {"camera", {{"model", o.camera.resolved()}, {"focal_log_sigma", o.fit.focal_log_sigma}, {"focal", cams.source}}},
      {"prepare_seconds", in.seconds},
      {"seconds", rep.seconds},
      {"device", ctx.caps().name},
      {"loss_history", rep.loss_history}};
  io::write_json((out.path() / "report.json").string(), report);
  out.commit();
  std::printf(
      "fit: %zu face(s), %d steps in %.1f s on %s (faces found in %.1f s); landmark RMSE %.2f px; results in %s\n",
      jobs.size(), rep.steps, rep.seconds, ctx.caps().name.c_str(), in.seconds, rmse, o.out.c_str());
  return in.failed.empty() ? 0 : 2;
}

}  // namespace

void register_fit(CLI::App& app, Action& action) {
  auto o = std::make_shared<FitCommand>();
  CLI::App* sub = app.add_subcommand(
      "fit", "Fit pose, identity, AUs, albedo and light to photos (faces found by dlib, or --landmarks)");
  add_device_options(*sub, o->dev);
  sub->add_option("--model", o->model, "Face model file (default: $AUFACE_MODEL)");
  sub->add_flag("--overwrite", o->overwrite,
                "Replace an existing output folder that holds files auface did not write (auface's own are replaced "
                "whole anyway)");
  sub->add_option("IMAGE", o->images,
                  "Photos of one person (any size), folders of frames or video files; all share the identity")
      ->required();
  add_input_options(*sub, o->reading,
                    "Frames kept per folder or video (default 100; they are fitted in one batch; 0: all)");
  sub->add_option("--landmarks", o->find.landmark_files,
                  "68 landmarks per photo, in order (iBUG .pts or 'x y' lines); default: detected by dlib");
  sub->add_option("-o,--output", o->out,
                  "Folder for params.json, aus.csv, report.json and per face mesh_N.obj, overlay_N.png, shape_N.png, "
                  "mask_N.png, landmarks_N.pts")
      ->required();
  sub->add_option("--face", o->find.face,
                  "Faces to fit: largest, all (each its own identity), or a number (0 = largest)");
  sub->add_option("--landmark-model", o->find.landmark_model,
                  "dlib 68-point shape predictor (default: $AUFACE_LANDMARK_MODEL, else libdlib-data's)");
  sub->add_option("--size", o->prep.size, "Side of the aligned face crop the fit works on, pixels")
      ->check(CLI::Range(64, 1024));
  sub->add_flag("--no-align", o->no_align, "Fit the photos as they are (no crop; they must have one size)");
  sub->add_flag("--no-skin-mask", o->no_skin, "Let every covered pixel count in the photometric loss");
  sub->add_option("--camera", o->camera.model,
                  "Camera model: weak (default: the paper's weak perspective, Eq. 11) or pinhole (focal length from "
                  "--focal-mm or the photo's EXIF, else the face on the axis 1.5 m away)")
      ->check(CLI::IsMember({"weak", "pinhole"}));
  sub->add_option(
         "--focal-mm", o->camera.focal_35mm,
         "The photos' focal length, 35 mm equivalent, mm (a pinhole camera; with --camera pinhole the default is "
         "the EXIF's)")
      ->check(positive());
  sub->add_option("--focal-sigma", o->fit.focal_log_sigma,
                  "Refine the pinhole's focal length in the landmark stage, with a log-normal prior of this width "
                  "(standard deviation of log f; default 0: fixed; 1 lets the distance range over a factor e)")
      ->check(non_negative());
  sub->add_option("--landmark-steps", o->fit.landmark_steps,
                  "Steps of the landmark stage (gauss-newton: at most this many iterations; it stops when converged)")
      ->check(CLI::Range(0, 100000));
  sub->add_option("--landmark-solver", o->fit.landmark_solver,
                  "Landmark stage: gauss-newton (CPU, a few iterations), adam (GPU steps), or auto (gauss-newton "
                  "unless --fit-eta or an AU term asks for adam)")
      ->check(CLI::IsMember({"auto", "gauss-newton", "adam"}));
  sub->add_option("--photo-steps", o->fit.photo_steps, "Steps of the photometric stage")->check(CLI::Range(0, 100000));
  sub->add_option("--lr", o->fit.lr, "Adam learning rate")->check(positive());
  sub->add_option("--w-landmark", o->fit.w_landmark, "Landmark loss weight (pixels^2)")->check(non_negative());
  sub->add_option("--w-photo", o->fit.w_photo, "Photometric loss weight")->check(non_negative());
  sub->add_option("--w-beta", o->fit.w_beta, "Weight of the identity coefficients' L2 term (Eq. 16)")
      ->check(non_negative());
  sub->add_option("--w-alpha", o->fit.w_alpha, "Weight of the AU coefficients' L2 term (Eq. 16)")
      ->check(non_negative());
  sub->add_option("--alpha-min", o->fit.alpha_lower,
                  "Lower bound of the AU intensities alpha (default 0: no AU moves backwards)");
  sub->add_option("--alpha-max", o->fit.alpha_upper, "Upper bound of the AU intensities alpha (default: none)")
      ->check(positive());
  sub->add_option("--landmark-sigma", o->fit.landmark_sigma_px,
                  "Noise of the landmarks, pixels of the fitted crop (sets the landmark stage's identity prior; "
                  "default 1.5 for a detector at --size 224, about 0.5 for exact landmarks)")
      ->check(non_negative());
  sub->add_option("--beta-bound", o->fit.beta_bound,
                  "Bound on every identity coefficient, in standard deviations (default 3)")
      ->check(positive());
  sub->add_option("--landmark-weights", o->fit.landmark_weights,
                  "uniform, deep3d (default) or deep3d-inner (deep3d without the jaw contour)")
      ->check(CLI::IsMember({"uniform", "deep3d", "deep3d-inner"}));
  o->fit.landmark_embedding = "detector";  // photos' landmarks come from 2D detectors
  sub->add_option("--landmark-embedding", o->fit.landmark_embedding,
                  "Which model vertices the landmarks are: detector (default: where 2D detectors such as dlib put "
                  "them; the jaw contour on the face's outline for each pose) or model (the model's own landmark "
                  "vertices: for landmarks projected from the model, e.g. its renders)")
      ->check(CLI::IsMember({"detector", "model"}));
  sub->add_flag("--fit-eta", o->fit.fit_eta, "Also fit the AU-blendshape coefficients eta");
  sub->add_option("--w-au-corr", o->fit.w_au_corr, "Weight of the AU-relationship prior term (Eq. 10)")
      ->check(non_negative());
  sub->add_option("--w-deformation", o->fit.w_deformation, "Weight of the deformation-gradient term (Eq. 15)")
      ->check(non_negative());
  sub->add_option("--prior", o->fit.prior_file, "AU prior file (default: the data-free prior)")
      ->check(CLI::ExistingFile);
  sub->add_option("--tau", o->fit.au_probability.tau, "AU threshold tau of Eq. 7 (aus.csv)");
  sub->add_option("--epsilon", o->fit.au_probability.eps, "AU temperature epsilon of Eq. 7 (aus.csv)")
      ->check(positive());
  sub->add_flag("--quiet", o->quiet, "No progress output");
  sub->callback([o, &action] { action = [o] { return run_fit(*o); }; });
}

}  // namespace auface::cli
