// auface fit: analysis-by-synthesis fitting of the face model to photos with landmarks.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "error.h"
#include "io/image.h"
#include "io/landmarks.h"
#include "model/face_model.h"
#include "model/obj.h"
#include "render/fitter.h"
#include "vk/context.h"

namespace auface::cli {

namespace fs = std::filesystem;

namespace {

void write_text(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw Error("cannot write '" + path.string() + "'");
    out << text;
    if (!out) throw Error("writing '" + path.string() + "' failed (disk full?)");
  }
  fs::rename(tmp, path);
}

}  // namespace

void register_fit(CLI::App& app, Action& action) {
  struct Opt {
    DeviceOptions dev;
    std::string model, out;
    std::vector<std::string> images, landmarks;
    render::FitOptions fit;
    bool quiet = false;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = app.add_subcommand("fit", "Fit pose, identity, AUs, albedo and light to photos with 68 landmarks");
  add_device_options(*sub, o->dev);
  sub->add_option("--model", o->model, "Face model file")->required();
  sub->add_option("IMAGE", o->images, "Photos of one person (same size); they share the identity")->required();
  sub->add_option("--landmarks", o->landmarks, "68 landmarks per photo, in order (iBUG .pts or 'x y' lines)")->required();
  sub->add_option("-o,--output", o->out, "Folder for params.json, mesh_N.obj, overlay_N.png, report.json")->required();
  sub->add_option("--landmark-steps", o->fit.landmark_steps, "Steps of the landmark stage")->check(CLI::Range(0, 100000));
  sub->add_option("--photo-steps", o->fit.photo_steps, "Steps of the photometric stage")->check(CLI::Range(0, 100000));
  sub->add_option("--lr", o->fit.lr, "Adam learning rate")->check(CLI::PositiveNumber);
  sub->add_option("--w-landmark", o->fit.w_landmark, "Landmark loss weight (pixels^2)");
  sub->add_option("--w-photo", o->fit.w_photo, "Photometric loss weight");
  sub->add_option("--landmark-weights", o->fit.landmark_weights, "uniform or deep3d")->check(CLI::IsMember({"uniform", "deep3d"}));
  sub->add_flag("--fit-eta", o->fit.fit_eta, "Also fit the AU-blendshape coefficients eta");
  sub->add_option("--w-au-corr", o->fit.w_au_corr, "Weight of the AU-relationship prior term (Eq. 10)");
  sub->add_option("--w-deformation", o->fit.w_deformation, "Weight of the deformation-gradient term (Eq. 15)");
  sub->add_option("--prior", o->fit.prior_file, "AU prior file (default: the data-free prior)")->check(CLI::ExistingFile);
  sub->add_flag("--quiet", o->quiet, "No progress output");
  sub->callback([o, &action] {
    action = [o] {
      if (o->images.size() != o->landmarks.size())
        throw InputError("fit: " + std::to_string(o->images.size()) + " images but " +
                         std::to_string(o->landmarks.size()) + " landmark files; give one per image, in order");
      const model::FaceModel m = model::load_model(o->model);
      std::vector<io::Image> photos;
      std::vector<std::vector<float>> lms;
      for (size_t i = 0; i < o->images.size(); ++i) {
        photos.push_back(io::read_image_rgb(o->images[i]));
        lms.push_back(io::read_landmarks(o->landmarks[i], model::kLandmarks));
      }
      vk::ContextOptions co;
      if (!o->dev.device.empty()) co.device = o->dev.device;
      if (o->dev.validation) co.validation = true;
      vk::Context ctx(co);
      render::FaceFitter fitter(ctx, m, photos, lms);
      auto last = std::chrono::steady_clock::now();
      if (!o->quiet)
        o->fit.progress = [&](int step, int total, double loss) {
          const auto now = std::chrono::steady_clock::now();
          if (step == total || std::chrono::duration<double>(now - last).count() > 0.5) {
            std::fprintf(stderr, "\rfit: step %d/%d  loss %.5f", step, total, loss);
            last = now;
          }
        };
      const render::FitReport rep = fitter.fit(o->fit);
      if (!o->quiet) std::fprintf(stderr, "\n");

      // Everything is computed; now the outputs, each written whole.
      fs::create_directories(o->out);
      const fs::path dir(o->out);
      nlohmann::json params = nlohmann::json::array();
      for (size_t b = 0; b < photos.size(); ++b) {
        params.push_back(render::params_to_json(rep.params[b], m));
        model::write_obj((dir / ("mesh_" + std::to_string(b) + ".obj")).string(), fitter.renderer().shape(int64_t(b)),
                         m.triangles);
        io::Image overlay = photos[b];
        const io::Image rendered = fitter.renderer().image(int64_t(b));
        const auto cov = fitter.renderer().coverage(int64_t(b));
        for (size_t i = 0; i < cov.size(); ++i)
          for (int c = 0; c < 3; ++c)
            if (cov[i] > 0) overlay.pixels[3 * i + c] = 0.5f * overlay.pixels[3 * i + c] + 0.5f * rendered.pixels[3 * i + c];
        io::write_image((dir / ("overlay_" + std::to_string(b) + ".png")).string(), overlay);
      }
      write_text(dir / "params.json", (photos.size() == 1 ? params[0] : params).dump(2) + "\n");
      const nlohmann::json report = {{"images", o->images},
                                     {"landmark_rmse_px", rep.landmark_rmse_px},
                                     {"photometric_loss", rep.photo_loss},
                                     {"final_loss", rep.final_loss},
                                     {"steps", rep.steps},
                                     {"landmark_steps", o->fit.landmark_steps},
                                     {"photo_steps", o->fit.photo_steps},
                                     {"seconds", rep.seconds},
                                     {"device", ctx.caps().name},
                                     {"loss_history", rep.loss_history}};
      write_text(dir / "report.json", report.dump(2) + "\n");
      std::printf("fit: %d steps in %.1f s on %s; landmark RMSE %.2f px; results in %s\n", rep.steps, rep.seconds,
                  ctx.caps().name.c_str(), rep.landmark_rmse_px, o->out.c_str());
      return 0;
    };
  });
}

}  // namespace auface::cli
