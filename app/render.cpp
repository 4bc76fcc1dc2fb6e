// auface render: a face from parameters (the synthetic-data generator);
// auface model render-masks: the AU masks on the neutral face, one PNG per AU.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "error.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/landmarks.h"
#include "model/face_model.h"
#include "model/mesh.h"
#include "model/obj.h"
#include "render/face_renderer.h"
#include "vk/context.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

struct RenderFaceCommand {
  DeviceOptions dev;
  std::string model, params, out, mesh_out, landmarks_out, params_out;
  int size = 224;
};

int run_render_face(const RenderFaceCommand& o) {
  // Every destination is checked before any work, and the set is written all or nothing.
  std::vector<std::string> outs;
  for (const std::string* f : {&o.out, &o.mesh_out, &o.landmarks_out, &o.params_out}) {
    if (f->empty()) continue;
    const fs::path parent = fs::absolute(*f).parent_path();
    if (!io::is_folder(parent))
      throw InputError("render: cannot write '" + *f + "': the folder '" + parent.string() + "' does not exist");
    if (io::is_folder(*f)) throw InputError("render: '" + *f + "' is a folder; give a file name");
    if (std::find(outs.begin(), outs.end(), *f) != outs.end())
      throw InputError("render: '" + *f + "' is given for two outputs");
    outs.push_back(*f);
  }
  const model::FaceModel m = model::load_model(o.model);
  const render::FaceParams p = o.params.empty()
                                   ? render::default_params(m, o.size)
                                   : render::params_from_json(io::read_json_file(o.params, "params file"), m, o.size);
  vk::Context ctx(context_options(o.dev));
  ops::RasterOptions ro;
  ro.width = ro.height = o.size;
  render::FaceRenderer r(ctx, m, 1, ro);
  r.render({p});
  // Everything is computed before anything is written; each file is written whole.
  const io::Image img = r.image(0);
  const auto S = r.shape(0);
  const auto lm = r.landmarks_2d(0);
  std::vector<std::string> written;
  try {
    io::write_image(o.out, img);
    written.push_back(o.out);
    if (!o.mesh_out.empty()) model::write_obj(o.mesh_out, S, m.triangles), written.push_back(o.mesh_out);
    if (!o.landmarks_out.empty()) io::write_pts(o.landmarks_out, lm), written.push_back(o.landmarks_out);
    if (!o.params_out.empty()) io::write_json(o.params_out, render::params_to_json(p, m));
  } catch (...) {
    std::error_code ec;
    for (const auto& f : written) fs::remove(f, ec);  // none of the set stays
    throw;
  }
  double cov = 0;
  for (float c : r.coverage(0)) cov += c;
  std::printf("rendered %dx%d, face covers %.1f%% of the image -> %s\n", o.size, o.size,
              100.0 * cov / (double(o.size) * o.size), o.out.c_str());
  return 0;
}

void register_render_face(CLI::App& app, Action& action) {
  auto o = std::make_shared<RenderFaceCommand>();
  CLI::App* sub = app.add_subcommand("render", "Render a face from parameters (pose, beta, alpha, eta, delta, gamma)");
  add_device_options(*sub, o->dev);
  sub->add_option("--model", o->model, "Face model file")->required();
  sub->add_option("--params", o->params, "Parameters JSON (docs/render.md); default: the mean face, frontal");
  sub->add_option("-o,--output", o->out, "Image to write (.png, .jpg, ...)")->required();
  sub->add_option("--size", o->size, "Image width and height in pixels")->check(CLI::Range(16, 4096));
  sub->add_option("--mesh-out", o->mesh_out, "Also write the 3D shape S (model units) as OBJ");
  sub->add_option("--landmarks-out", o->landmarks_out, "Also write the 68 projected landmarks (iBUG .pts)");
  sub->add_option("--params-out", o->params_out, "Also write the full parameters used (JSON)");
  sub->callback([o, &action] { action = [o] { return run_render_face(*o); }; });
}

struct ModelRenderMasksCommand {
  DeviceOptions dev;
  std::string model, dir;
  int size = 256;
};

int run_model_render_masks(const ModelRenderMasksCommand& o) {
  const model::FaceModel m = model::load_model(o.model);
  vk::Context ctx(context_options(o.dev));
  ops::RasterOptions ro;
  ro.width = ro.height = o.size;
  render::FaceRenderer r(ctx, m, 1, ro);
  r.render({render::default_params(m, o.size)});
  const auto n = r.normals.download<float>();  // camera frame
  fs::create_directories(o.dir);
  for (int64_t k = 0; k < m.au_count(); ++k) {
    // Grey skin, red where W_k = 1, shaded by a light from the camera.
    std::vector<float> colors(size_t(m.vertices) * 3);
    for (int64_t v = 0; v < m.vertices; ++v) {
      const float w = m.au_masks[k * m.vertices + v];
      const float light = 0.25f + 0.75f * std::max(0.0f, n[3 * v + 2]);
      const float base[3] = {0.75f, 0.75f, 0.75f}, red[3] = {0.95f, 0.15f, 0.1f};
      for (int c = 0; c < 3; ++c) colors[3 * v + c] = light * ((1 - w) * base[c] + w * red[c]);
    }
    r.colors.upload(colors);
    vk::Recorder rec(ctx);
    rec.begin();
    ops::interpolate(rec, r.colors, r.rast, r.device_model().triangles, r.rgb);
    rec.end();
    rec.run();
    const std::string file = (fs::path(o.dir) / ("AU" + std::to_string(m.au_ids[k]) + ".png")).string();
    io::write_image(file, r.image(0, {1, 1, 1}));
    std::printf("AU%d (%s) -> %s\n", m.au_ids[k], m.au_names[k].c_str(), file.c_str());
  }
  return 0;
}

void register_model_render_masks(CLI::App& app, Action& action) {
  auto o = std::make_shared<ModelRenderMasksCommand>();
  CLI::App* sub = app.add_subcommand("render-masks", "Render each AU mask W_k on the neutral face (PNG per AU)");
  add_device_options(*sub, o->dev);
  sub->add_option("FILE", o->model, "Face model file")->required();
  sub->add_option("-o,--output", o->dir, "Folder for AU<id>.png (created if missing)")->required();
  sub->add_option("--size", o->size, "Image size in pixels")->check(CLI::Range(16, 4096));
  sub->callback([o, &action] { action = [o] { return run_model_render_masks(*o); }; });
}

}  // namespace

void register_render(CLI::App& app, CLI::App& model_app, Action& action) {
  register_render_face(app, action);
  register_model_render_masks(model_app, action);
}

}  // namespace auface::app
