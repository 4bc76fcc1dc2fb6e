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
#include "model/face_model.h"
#include "model/obj.h"
#include "ops/shade.h"
#include "trainer/photo_input.h"
#include "trainer/fitter.h"
#include "vk/context.h"

namespace auface::cli {

namespace fs = std::filesystem;

namespace {

// One face to fit: where it came from and its prepared crop.
struct Job {
  size_t image;
  int face_id;
  const frontend::DetectedFace* detection;  // nullptr for a landmark file
  frontend::PreparedFace face;
};

// The model with a uniform grey albedo: the shape picture shows geometry, not texture.
model::FaceModel grey_model(const model::FaceModel& m) {
  model::FaceModel g = m;
  std::fill(g.albedo_mean.begin(), g.albedo_mean.end(), 0.72f);
  std::fill(g.albedo_basis.begin(), g.albedo_basis.end(), 0.0f);
  return g;
}

// A fixed light for the shape picture: ambient plus a key light from the camera's upper left.
std::vector<float> shape_light() {
  const float y0 = ops::neutral_sh()[0];
  std::vector<float> g(27, 0.0f);
  for (int c = 0; c < 3; ++c) {
    g[size_t(c * 9 + 0)] = 0.45f * y0;
    g[size_t(c * 9 + 1)] = 0.25f * y0;   // (1,-1): y, from above
    g[size_t(c * 9 + 2)] = 0.45f * y0;   // (1, 0): z, from the camera
    g[size_t(c * 9 + 3)] = -0.20f * y0;  // (1, 1): x, from the image left
  }
  return g;
}

// A crop-frame picture and its coverage, taken back to the photo's frame.
struct Back {
  io::Image rgb;
  std::vector<float> alpha;
};
Back to_photo(const io::Image& crop_rgb, const std::vector<float>& crop_cov, const frontend::PreparedFace& f,
              const io::Image& photo) {
  Back b;
  b.rgb = frontend::warp(crop_rgb, f.to_photo, photo.width, photo.height, "triangle");
  const io::Image cov{crop_rgb.width, crop_rgb.height, 1, crop_cov};
  b.alpha = frontend::warp(cov, f.to_photo, photo.width, photo.height, "triangle").pixels;
  // The render's colours are premultiplied by its coverage after the filter: undo that at
  // the soft silhouette so edges do not darken.
  for (size_t i = 0; i < b.alpha.size(); ++i)
    if (b.alpha[i] > 1e-3f)
      for (int c = 0; c < 3; ++c) b.rgb.pixels[3 * i + c] = std::min(1.0f, b.rgb.pixels[3 * i + c] / b.alpha[i]);
  return b;
}

std::vector<float> times(const std::vector<float>& a, const std::vector<float>& b) {
  std::vector<float> r(a.size());
  for (size_t i = 0; i < a.size(); ++i) r[i] = a[i] * b[i];
  return r;
}

}  // namespace

void register_fit(CLI::App& app, Action& action) {
  struct Opt {
    DeviceOptions dev;
    std::string model, out;
    std::vector<std::string> images;
    FaceFinding find;
    io::FrameSelection frames{1, 100};
    frontend::PrepareOptions prep;
    bool no_align = false, no_skin = false;
    train::FitOptions fit;
    bool quiet = false;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = app.add_subcommand(
      "fit", "Fit pose, identity, AUs, albedo and light to photos (faces found by dlib, or --landmarks)");
  add_device_options(*sub, o->dev);
  sub->add_option("--model", o->model, "Face model file (default: $AUFACE_MODEL)");
  sub->add_option("IMAGE", o->images,
                  "Photos of one person (any size), folders of frames or video files; all share the identity")
      ->required();
  sub->add_option("--every", o->frames.every, "Keep one frame in K of a folder or video")->check(CLI::PositiveNumber);
  sub->add_option("--max-frames", o->frames.max_frames,
                  "Frames kept per folder or video (default 100; they are fitted in one batch; 0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--landmarks", o->find.landmark_files,
                  "68 landmarks per photo, in order (iBUG .pts or 'x y' lines); default: detected by dlib");
  sub->add_option("-o,--output", o->out,
                  "Folder for params.json, aus.csv, report.json and per face mesh_N.obj, overlay_N.png, shape_N.png, "
                  "mask_N.png, landmarks_N.pts")
      ->required();
  sub->add_option("--face", o->find.face, "Faces to fit: largest, all (each its own identity), or a number (0 = largest)");
  sub->add_option("--landmark-model", o->find.landmark_model,
                  "dlib 68-point shape predictor (default: $AUFACE_LANDMARK_MODEL, else libdlib-data's)");
  sub->add_option("--size", o->prep.size, "Side of the aligned face crop the fit works on, pixels")->check(CLI::Range(64, 1024));
  sub->add_flag("--no-align", o->no_align, "Fit the photos as they are (no crop; they must have one size)");
  sub->add_flag("--no-skin-mask", o->no_skin, "Let every covered pixel count in the photometric loss");
  sub->add_option("--landmark-steps", o->fit.landmark_steps, "Steps of the landmark stage")->check(CLI::Range(0, 100000));
  sub->add_option("--photo-steps", o->fit.photo_steps, "Steps of the photometric stage")->check(CLI::Range(0, 100000));
  sub->add_option("--lr", o->fit.lr, "Adam learning rate")->check(CLI::PositiveNumber);
  sub->add_option("--w-landmark", o->fit.w_landmark, "Landmark loss weight (pixels^2)");
  sub->add_option("--w-photo", o->fit.w_photo, "Photometric loss weight");
  sub->add_option("--w-beta", o->fit.w_beta, "Weight of the identity coefficients' L2 term (Eq. 16)");
  sub->add_option("--w-alpha", o->fit.w_alpha, "Weight of the AU coefficients' L2 term (Eq. 16)");
  sub->add_option("--alpha-min", o->fit.alpha_lower, "Lower bound of the AU intensities alpha (default 0: no AU moves backwards)");
  sub->add_option("--alpha-max", o->fit.alpha_upper, "Upper bound of the AU intensities alpha (default: none)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--landmark-weights", o->fit.landmark_weights, "uniform or deep3d")->check(CLI::IsMember({"uniform", "deep3d"}));
  sub->add_flag("--fit-eta", o->fit.fit_eta, "Also fit the AU-blendshape coefficients eta");
  sub->add_option("--w-au-corr", o->fit.w_au_corr, "Weight of the AU-relationship prior term (Eq. 10)");
  sub->add_option("--w-deformation", o->fit.w_deformation, "Weight of the deformation-gradient term (Eq. 15)");
  sub->add_option("--prior", o->fit.prior_file, "AU prior file (default: the data-free prior)")->check(CLI::ExistingFile);
  sub->add_option("--tau", o->fit.au_probability.tau, "AU threshold tau of Eq. 7 (aus.csv)");
  sub->add_option("--epsilon", o->fit.au_probability.eps, "AU temperature epsilon of Eq. 7 (aus.csv)")->check(CLI::PositiveNumber);
  sub->add_flag("--quiet", o->quiet, "No progress output");
  sub->callback([o, &action] {
    action = [o] {
      if (o->model.empty()) {
        const char* env = std::getenv("AUFACE_MODEL");
        if (!env || !*env)
          throw InputError("fit: no face model: give --model FILE or set AUFACE_MODEL (tools/setup.sh writes "
                           "build/models/ict_narrow.h5)");
        o->model = env;
      }
      o->prep.align = !o->no_align;
      o->prep.skin_mask = !o->no_skin;
      const model::FaceModel m = model::load_model(o->model);

      // 1. Faces and landmarks, then the aligned crops. An image that fails is reported and skipped.
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<PhotoFaces> photos = load_photos(o->images, o->frames);
      find_faces(photos, o->find);
      std::vector<Job> jobs;
      bool several_in_one = false;
      for (size_t i = 0; i < photos.size(); ++i) {
        PhotoFaces& p = photos[i];
        if (!p.error.empty()) continue;
        try {
          if (!o->prep.align && (p.photo.width != photos[0].photo.width || p.photo.height != photos[0].photo.height))
            throw InputError("fit --no-align: '" + p.path + "' is " + std::to_string(p.photo.width) + "x" +
                             std::to_string(p.photo.height) + ", unlike the first photo; drop --no-align to crop them");
          for (size_t f : p.selected)
            jobs.push_back(Job{i, int(f), p.from_file ? nullptr : &p.faces[f],
                               frontend::prepare_face(p.photo, p.faces[f].landmarks, o->prep)});
          several_in_one |= p.selected.size() > 1;
        } catch (const InputError& e) {
          p.error = e.what();
          while (!jobs.empty() && jobs.back().image == i) jobs.pop_back();
        }
      }
      const double prepare_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::vector<size_t> failed;
      for (size_t i = 0; i < photos.size(); ++i)
        if (!photos[i].error.empty()) {
          failed.push_back(i);
          std::fprintf(stderr, "auface: error: %s\n", photos[i].error.c_str());
        }
      if (jobs.empty()) throw InputError(photos.size() == 1 ? photos[0].error : "fit: no image had a usable face");

      // 2. The fit, all faces in one batch. Faces of one photo are different people.
      std::vector<io::Image> crops;
      std::vector<std::vector<float>> lms;
      std::vector<float> masks;
      for (const Job& j : jobs) {
        crops.push_back(j.face.crop);
        lms.push_back(j.face.landmarks);
        masks.insert(masks.end(), j.face.mask.begin(), j.face.mask.end());
      }
      o->fit.share_identity = !several_in_one;
      vk::Context ctx(context_options(o->dev));
      train::FaceFitter fitter(ctx, m, crops, lms, masks);
      auto last = std::chrono::steady_clock::now();
      if (!o->quiet)
        o->fit.progress = [&](int step, int total, double loss) {
          const auto now = std::chrono::steady_clock::now();
          if (step == total || std::chrono::duration<double>(now - last).count() > 0.5) {
            std::fprintf(stderr, "\rfit: %zu face(s), step %d/%d  loss %.5f", crops.size(), step, total, loss);
            last = now;
          }
        };
      const train::FitReport rep = fitter.fit(o->fit);
      if (!o->quiet) std::fprintf(stderr, "\n");

      // 3. The shape pictures: the fitted meshes in grey under a fixed light, same poses.
      const model::FaceModel grey = grey_model(m);
      ops::RasterOptions ro;
      ro.width = crops[0].width;
      ro.height = crops[0].height;
      render::FaceRenderer shaper(ctx, grey, int64_t(jobs.size()), ro);
      std::vector<render::FaceParams> shape_params;
      for (const auto& p : rep.params) {
        render::FaceParams q = p;
        std::fill(q.delta.begin(), q.delta.end(), 0.0f);
        q.gamma = shape_light();
        shape_params.push_back(q);
      }
      shaper.render(shape_params);

      // 4. Everything is computed; now the outputs, each written whole.
      fs::create_directories(o->out);
      const fs::path dir(o->out);
      nlohmann::json params = nlohmann::json::array(), faces = nlohmann::json::array();
      std::string csv = au::csv_header(m.au_ids);
      double se_photo = 0;
      for (size_t b = 0; b < jobs.size(); ++b) {
        const Job& j = jobs[b];
        const io::Image& photo = photos[j.image].photo;
        const std::string n = std::to_string(b);
        render::FaceParams p = rep.params[b];
        p.pose = frontend::pose_to_photo(p.pose, j.face.to_photo);
        params.push_back(render::params_to_json(p, m));
        model::write_obj((dir / ("mesh_" + n + ".obj")).string(), fitter.renderer().shape(int64_t(b)), m.triangles);

        const auto cov = fitter.renderer().coverage(int64_t(b));
        io::Image overlay = photo;
        const Back r = to_photo(fitter.renderer().image(int64_t(b)), cov, j.face, photo);
        frontend::blend(overlay, r.rgb, r.alpha, 0.5f);
        io::write_image((dir / ("overlay_" + n + ".png")).string(), overlay);

        io::Image shape = photo;
        frontend::dim(shape, 0.35f);
        const Back s = to_photo(shaper.image(int64_t(b)), shaper.coverage(int64_t(b)), j.face, photo);
        frontend::blend(shape, s.rgb, s.alpha, 1.0f);
        io::write_image((dir / ("shape_" + n + ".png")).string(), shape);

        // The mask the photometric loss used: skin mask times the render's coverage.
        const io::Image mask_crop{j.face.crop.width, j.face.crop.height, 1, times(j.face.mask, cov)};
        io::write_image((dir / ("mask_" + n + ".png")).string(),
                        frontend::warp(mask_crop, j.face.to_photo, photo.width, photo.height, "triangle"));

        const auto fitted = j.face.to_photo.map(fitter.renderer().landmarks_2d(int64_t(b)));
        io::write_pts((dir / ("landmarks_" + n + ".pts")).string(), fitted);
        const auto& target = photos[j.image].faces[size_t(j.face_id)].landmarks;
        double se = 0;
        for (size_t k = 0; k < fitted.size(); ++k) se += double(fitted[k] - target[k]) * (fitted[k] - target[k]);
        se_photo += se;

        const au::Detection d = au::detect(rep.params[b].alpha, o->fit.au_probability);
        csv += au::csv_row(photos[j.image].path, j.face_id, &d, m.au_ids.size());
        nlohmann::json aus = nlohmann::json::object();
        for (size_t k = 0; k < m.au_ids.size(); ++k)
          aus["AU" + std::to_string(m.au_ids[k])] = {
              {"intensity", d.intensity[k]}, {"occurrence", d.occurrence[k]}, {"probability", d.probability[k]}};
        nlohmann::json face = {{"index", b},
                               {"image", photos[j.image].path},
                               {"face_id", j.face_id},
                               {"landmarks", j.detection ? "detected" : "file"},
                               {"eye_distance_px", j.face.eye_distance_px},
                               {"landmark_rmse_px", std::sqrt(se / double(model::kLandmarks))},
                               {"crop", {{"size", j.face.crop.width},
                                         {"photo_to_crop", {j.face.to_crop.a, j.face.to_crop.b, j.face.to_crop.tx,
                                                            j.face.to_crop.ty}}}},
                               {"warnings", j.face.warnings},
                               {"aus", aus}};
        if (j.detection)
          face["detection"] = {{"box", {j.detection->x0, j.detection->y0, j.detection->x1, j.detection->y1}},
                               {"score", j.detection->score}};
        faces.push_back(face);
        for (const auto& w : j.face.warnings) std::fprintf(stderr, "auface: warning: %s: %s\n", photos[j.image].path.c_str(), w.c_str());
      }
      nlohmann::json failures = nlohmann::json::array();
      for (size_t i : failed) {
        csv += au::csv_row(photos[i].path, 0, nullptr, m.au_ids.size());
        failures.push_back({{"image", photos[i].path}, {"error", photos[i].error}});
      }
      io::write_atomically((dir / "aus.csv").string(), [&](std::ostream& s) { s << csv; });
      io::write_json((dir / "params.json").string(), jobs.size() == 1 ? params[0] : params);
      if (o->fit.share_identity && jobs.size() > 1) {
        // The subject's shared parameters: beta, and eta (fitted with --fit-eta, else the template).
        const auto& p0 = rep.params[0];
        nlohmann::json eta = nlohmann::json::array();
        const size_t M = size_t(m.expression_shapes());
        for (size_t k = 0; k < m.au_ids.size(); ++k)
          eta.push_back(std::vector<float>(p0.eta.begin() + long(k * M), p0.eta.begin() + long((k + 1) * M)));
        io::write_json((dir / "identity.json").string(), {{"frames", jobs.size()}, {"beta", p0.beta}, {"eta", eta},
                                           {"eta_fitted", o->fit.fit_eta}, {"au_ids", m.au_ids}});
      }
      const double rmse = std::sqrt(se_photo / double(jobs.size() * model::kLandmarks));
      nlohmann::json terms = nlohmann::json::object();  // the last step's weighted loss terms
      for (int t = 0; t < train::kTerms; ++t) terms[train::term_name(train::Term(t))] = rep.final_terms[size_t(t)];
      const nlohmann::json report = {{"images", o->images},
                                     {"faces", faces},
                                     {"failures", failures},
                                     {"shared_identity", o->fit.share_identity && jobs.size() > 1},
                                     {"landmark_rmse_px", rmse},
                                     {"landmark_rmse_crop_px", rep.landmark_rmse_px},
                                     {"photometric_loss", rep.photo_loss},
                                     {"final_loss", rep.final_loss},
                                     {"final_terms", terms},
                                     {"steps", rep.steps},
                                     {"landmark_steps", o->fit.landmark_steps},
                                     {"photo_steps", o->fit.photo_steps},
                                     {"au_probability", {{"tau", o->fit.au_probability.tau}, {"epsilon", o->fit.au_probability.eps}}},
                                     {"prepare_seconds", prepare_s},
                                     {"seconds", rep.seconds},
                                     {"device", ctx.caps().name},
                                     {"loss_history", rep.loss_history}};
      io::write_json((dir / "report.json").string(), report);
      std::printf("fit: %zu face(s), %d steps in %.1f s on %s (faces found in %.1f s); landmark RMSE %.2f px; results in %s\n",
                  jobs.size(), rep.steps, rep.seconds, ctx.caps().name.c_str(), prepare_s, rmse, o->out.c_str());
      return failed.empty() ? 0 : 2;
    };
  });
}

}  // namespace auface::cli
