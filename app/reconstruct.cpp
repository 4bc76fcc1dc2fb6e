// auface reconstruct --checkpoint W INPUT... -o DIR: the trained regressor on photos, frame
// folders or videos. The photo front end finds and aligns each face; one forward pass per
// batch of faces gives the coefficients; --refine K runs K photometric fitting steps from the
// prediction. A batch at a time from crops to outputs, so a long video is never held whole. Outputs as `auface fit` writes them (docs/frontend.md), plus the network's speed.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "fit/fitter.h"
#include "io/atomic_file.h"
#include "io/codec.h"
#include "io/output_folder.h"
#include "io/safetensors.h"
#include "results/face_results.h"
#include "train/predictor.h"

namespace auface::app {

namespace {

struct ReconstructCommand {
  DeviceOptions dev;
  std::string checkpoint, model, out;
  std::vector<std::string> inputs;
  results::FaceFinding find;
  results::InputReading reading{{1, 100}};
  int64_t batch = 8;
  int refine = 0;
  ops::AuProbability f;
  results::NeutralOptions neutral;
  bool quiet = false, overwrite = false;
};

// The coefficients of the faces `ready`: the network's prediction, then `refine` photometric
// steps from it; the writer gets them with the renderer that drew them.
void reconstruct_window(vk::Context& ctx, const model::FaceModel& m, const ReconstructCommand& o, train::Predictor& net,
                        results::PreparedInputs& in, const std::vector<size_t>& ready, results::ResultsWriter& writer) {
  std::vector<const frontend::PreparedFace*> faces;
  for (size_t j : ready) faces.push_back(&in.jobs[j].face);
  std::vector<render::FaceParams> params = net.predict(faces);
  if (o.refine == 0) {
    ops::RasterOptions ro;
    ro.width = ro.height = net.size();
    render::FaceRenderer renderer(ctx, m, int64_t(ready.size()), ro);
    renderer.render(params);
    writer.add(in, ready, params, renderer);
    return;
  }
  std::vector<io::Image> crops;
  std::vector<std::vector<float>> lms;
  std::vector<float> masks;
  for (const frontend::PreparedFace* f : faces) {
    crops.push_back(f->crop);
    lms.push_back(f->landmarks);
    masks.insert(masks.end(), f->mask.begin(), f->mask.end());
  }
  fit::FaceFitter fitter(ctx, m, crops, lms, masks);
  fitter.set_start(params);
  fit::FitOptions fo;
  fo.landmark_steps = 0;
  fo.photo_steps = o.refine;
  fo.share_identity = false;
  fo.landmark_embedding = fit::LandmarkEmbedding::Detector;  // detected landmarks
  fo.alpha_lower = net.alpha_bounds().lower;                 // the refinement keeps the network's range
  if (std::isfinite(net.alpha_bounds().upper)) fo.alpha_upper = net.alpha_bounds().upper;
  params = fitter.fit(fo).params;
  writer.add(in, ready, params, fitter.renderer());
}

int run_reconstruct(const ReconstructCommand& cmd) {
  const auto t0 = std::chrono::steady_clock::now();
  ReconstructCommand o = cmd;
  const io::SafeTensors st = io::read_safetensors(o.checkpoint);
  const train::CheckpointInfo info = train::read_checkpoint_info(st.metadata, o.checkpoint);
  if (!info.alpha_recorded)
    std::fprintf(stderr,
                 "auface: warning: %s was written before the network's AU intensities were bounded: they are clamped "
                 "at 0 (train again to learn within the bound)\n",
                 o.checkpoint.c_str());
  if (o.model.empty() && !info.model.empty() && io::path_exists(info.model)) o.model = info.model;
  if (o.model.empty())
    if (const char* e = std::getenv("AUFACE_MODEL")) o.model = e;
  if (o.model.empty()) throw InputError("reconstruct: no face model: give --model FILE or set AUFACE_MODEL");
  std::vector<std::string> inputs = o.inputs;
  inputs.insert(inputs.end(), o.find.landmark_files.begin(), o.find.landmark_files.end());
  inputs.insert(inputs.end(), {o.model, o.checkpoint, o.find.landmark_model});
  io::OutputFolder out(o.out, o.overwrite, inputs, "reconstruct");
  // dlib's models load while the face model is read and the device opened (as in `auface fit`).
  std::future<std::unique_ptr<results::FaceFinder>> finding =
      std::async(std::launch::async, [find = o.find] { return std::make_unique<results::FaceFinder>(find); });
  const model::FaceModel m = model::load_model(o.model);
  frontend::PrepareOptions prep;
  prep.size = info.size;
  vk::Context ctx(context_options(o.dev));
  io::preload_codecs();  // after the device: see `auface fit`
  const std::unique_ptr<results::FaceFinder> finder = finding.get();
  // A batch of faces at a time, from finding to outputs: a long video is never held whole.
  results::PreparedInputs in = results::scan_inputs(o.inputs, o.reading, *finder, size_t(o.batch), "reconstruct");
  train::Predictor net(ctx, m, o.checkpoint, info, std::min<int64_t>(o.batch, int64_t(in.jobs.size())));
  results::ResultsWriter writer(ctx, m, out.path(), o.f);
  std::vector<size_t> loaded;
  for (const std::vector<size_t>& window : results::photo_windows(in, o.batch)) {
    const std::vector<size_t> ready = next_window(in, loaded, window, o.reading, prep, "reconstruct");
    if (!ready.empty()) reconstruct_window(ctx, m, o, net, in, ready, writer);
  }
  if (writer.faces() == 0) throw InputError("reconstruct: no image had a usable face");
  // One video or folder is one person's frames (as `auface fit` takes them), so its AUs are
  // reported from that person's neutral; photos given one by one may be anyone's.
  results::NeutralOptions neutral = o.neutral;
  neutral.one_person = one_sequence(o.inputs) && !in.several_in_one;
  const results::WrittenResults w = writer.finish(in, nullptr, false, neutral);
  const double ips = net.images_per_s();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  io::write_json((out.path() / "report.json").string(), {{"inputs", o.inputs},
                                                         {"neutral", w.neutral},
                                                         {"checkpoint", o.checkpoint},
                                                         {"network", info.arch},
                                                         {"faces", w.faces},
                                                         {"failures", w.failures},
                                                         {"undecodable_frames", w.undecodable_frames},
                                                         {"landmark_rmse_px", w.landmark_rmse_px},
                                                         {"network_images_per_s", ips},
                                                         {"refine_steps", o.refine},
                                                         {"prepare_seconds", in.seconds},
                                                         {"seconds", secs},
                                                         {"device", ctx.caps().name},
                                                         {"au_probability", {{"tau", o.f.tau}, {"epsilon", o.f.eps}}}});
  std::printf("reconstruct: %zu face(s), network %.1f images/s on %s%s; landmark RMSE %.2f px%s; results in %s\n",
              writer.faces(), ips, ctx.caps().name.c_str(), o.refine ? " + refinement" : "", w.landmark_rmse_px,
              w.undecodable_note().c_str(), o.out.c_str());
  out.commit();
  return in.failed.empty() ? 0 : 2;
}

}  // namespace

void register_reconstruct(CLI::App& app, Action& action) {
  auto o = std::make_shared<ReconstructCommand>();
  CLI::App* c = app.add_subcommand("reconstruct", "Run a trained checkpoint on photos, frame folders or videos");
  add_device_options(*c, o->dev);
  c->add_option("--checkpoint", o->checkpoint,
                "Checkpoint written by `auface train` (RUN/checkpoints/step_N.safetensors)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--model", o->model,
                "Face model the network was trained for (default: the checkpoint's, else $AUFACE_MODEL)");
  c->add_option("INPUT", o->inputs, "Photos, folders of frames or video files")->required();
  c->add_option("-o,--output", o->out, "Output folder (the files of `auface fit`)")->required();
  c->add_option("--batch", o->batch, "Faces per forward pass")->check(CLI::Range(1, 256));
  c->add_option("--refine", o->refine, "Photometric fitting steps from the network's prediction")
      ->check(CLI::Range(0, 10000));
  c->add_option("--landmarks", o->find.landmark_files, "68 landmarks per photo (default: detected by dlib)");
  c->add_option("--face", o->find.face, "Faces: largest, all, or a number");
  add_input_options(*c, o->reading, "Frames kept per folder or video (0: all)");
  c->add_option("--tau", o->f.tau, "AU threshold tau of Eq. 7");
  c->add_option("--epsilon", o->f.eps, "AU temperature epsilon of Eq. 7")->check(positive());
  add_neutral_options(*c, o->neutral);
  c->add_flag("--quiet", o->quiet, "No progress output");
  c->add_flag("--overwrite", o->overwrite,
              "Replace an existing output folder that holds files auface did not write (auface's own are replaced "
              "whole anyway)");
  c->callback([o, &action] { action = [o] { return run_reconstruct(*o); }; });
}

}  // namespace auface::app
