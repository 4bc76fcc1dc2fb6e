// auface fit: analysis-by-synthesis fitting of the face model to photos. Each photo's faces
// are found (dlib) or read from --landmarks, aligned and cropped (frontend/), fitted together
// (photos of one person share the identity), and the results mapped back to each photo.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "au/detect.h"
#include "cli.h"
#include "corpus.h"
#include "error.h"
#include "fit/fitter.h"
#include "fit/sequence.h"
#include "frontend/draw.h"
#include "frontend/prepare.h"
#include "io/atomic_file.h"
#include "io/codec.h"
#include "io/image.h"
#include "io/landmarks.h"
#include "io/output_folder.h"
#include "model/face_model.h"
#include "model/obj.h"
#include "ops/shade.h"
#include "results/face_results.h"
#include "vk/context.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

struct FitCommand {
  DeviceOptions dev;
  std::string model, out;
  std::vector<std::string> images;
  results::FaceFinding find;
  results::InputReading reading{{1, 100}};
  frontend::PrepareOptions prep;
  bool no_align = false, no_skin = false;
  fit::FitOptions fit;
  fit::SequenceOptions seq;
  results::CameraChoice camera;
  results::NeutralOptions neutral;
  bool temporal_given = false;  // --w-temporal on the command line (else kVideoTemporalWeight for a clip)
  bool quiet = false, overwrite = false;
  bool resume = false;        // go on from a sequence's partial results (io::Resumable)
  std::string options;        // the options given, as text (the partial results' signature)
  bool corpus = false;        // each input a video, a folder of videos or a list of them (run_corpus)
  std::string shard = "0/1";  // --shard K/N of a corpus
};

// The temporal term's weight when the input is one video or frame folder and --w-temporal is
// not given: the frames are consecutive, and their AUs should not jitter with the landmarks'
// noise (docs/evaluation.md, "The real check set": a neutral stretch 1.7 -> 1.2 active AUs per
// frame, a held smile's AU12 unchanged). Photos given one by one are not consecutive: 0.
inline constexpr float kVideoTemporalWeight = 0.3f;

std::string clock(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char b[32];
  if (s >= 3600)
    std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else
    std::snprintf(b, sizeof b, "%ld:%02ld", s / 60, s % 60);
  return b;
}

// The run's fit figures for report.json: one window's as they are; several windows' summed
// (steps, stage times) or averaged over the frames (losses; the landmark error as an RMS).
nlohmann::json fit_summary(const fit::SequenceReport& seq) {
  size_t frames = 0;
  double se = 0, photo = 0, loss = 0;
  std::array<double, objective::kTerms> terms{};
  int steps = 0;
  std::vector<std::pair<std::string, nlohmann::json>> stages;  // by name, in first-seen order
  const auto add_stages = [&](const fit::FitReport& r, const std::string& prefix) {
    for (const auto& st : r.stages) {
      const std::string name = prefix + st.name;
      auto it = std::find_if(stages.begin(), stages.end(), [&](const auto& e) { return e.first == name; });
      if (it == stages.end()) {
        stages.push_back({name, {{"name", name}, {"solver", st.solver}, {"steps", 0}, {"seconds", 0.0}, {"runs", 0}}});
        it = stages.end() - 1;
      }
      it->second["steps"] = it->second["steps"].get<int>() + st.steps;
      it->second["seconds"] = it->second["seconds"].get<double>() + st.seconds;
      it->second["runs"] = it->second["runs"].get<int>() + 1;
    }
  };
  if (!seq.identity_frames.empty()) add_stages(seq.identity, "identity ");
  nlohmann::json windows = nlohmann::json::array();
  for (const auto& w : seq.windows) {
    const double n = double(w.frames.size());
    frames += w.frames.size();
    se += w.fit.landmark_rmse_px * w.fit.landmark_rmse_px * n;
    photo += w.fit.photo_loss * n;
    loss += w.fit.final_loss * n;
    for (int t = 0; t < objective::kTerms; ++t) terms[size_t(t)] += w.fit.final_terms[size_t(t)] * n;
    steps += w.fit.steps;
    add_stages(w.fit, "");
    windows.push_back({{"first", w.frames.front()},
                       {"frames", w.frames.size()},
                       {"steps", w.fit.steps},
                       {"seconds", w.fit.seconds},
                       {"landmark_rmse_crop_px", w.fit.landmark_rmse_px},
                       {"photometric_loss", w.fit.photo_loss}});
  }
  const double n = double(std::max<size_t>(1, frames));
  nlohmann::json t = nlohmann::json::object();  // the last step's weighted loss terms
  for (int i = 0; i < objective::kTerms; ++i) t[objective::term_name(objective::Term(i))] = terms[size_t(i)] / n;
  nlohmann::json st = nlohmann::json::array();
  for (auto& e : stages) {
    if (e.second["runs"].get<int>() == 1) e.second.erase("runs");
    st.push_back(e.second);
  }
  nlohmann::json out = {{"landmark_rmse_crop_px", std::sqrt(se / n)},
                        {"photometric_loss", photo / n},
                        {"final_loss", loss / n},
                        {"final_terms", t},
                        {"steps", steps},
                        {"stages", st}};
  if (seq.windows.size() == 1) {
    out["loss_history"] = seq.windows[0].fit.loss_history;
  } else {
    out["windows"] = windows;
    if (!seq.identity_frames.empty())
      out["identity_pass"] = {{"keyframes", seq.identity_frames},
                              {"steps", seq.identity.steps},
                              {"seconds", seq.identity.seconds},
                              {"landmark_rmse_crop_px", seq.identity.landmark_rmse_px},
                              {"photometric_loss", seq.identity.photo_loss}};
  }
  return out;
}

// The temporal term's weight when --w-temporal is not given: kVideoTemporalWeight for one
// video or frame folder (consecutive frames), else 0.
void set_temporal_default(FitCommand& o) {
  if (!o.temporal_given) o.fit.w_temporal = one_sequence(o.images) ? kVideoTemporalWeight : 0.0f;
}

// The face model (--model, else $AUFACE_MODEL) and the options that depend on each other.
void resolve_options(FitCommand& o) {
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
  set_temporal_default(o);
  if (o.fit.focal_log_sigma > 0 && o.camera.resolved() != "pinhole")
    throw InputError("fit: --focal-sigma refines a pinhole camera's focal length: add --camera pinhole");
  results::check_camera_choice(o.camera);
}

// The progress line on stderr, at most twice a second: the steps of a single window, else the
// identity pass and then frames per second with the time left.
std::function<void(const fit::SequenceProgress&)> progress_printer(size_t faces, bool several,
                                                                   int64_t identity_frames) {
  auto last = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [=](const fit::SequenceProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    const bool end = p.step == p.steps;
    if (!end && std::chrono::duration<double>(now - *last).count() < 0.5) return;
    *last = now;
    if (!several) {
      std::fprintf(stderr, "\rfit: %zu face(s), step %d/%d  loss %.5f", faces, p.step, p.steps, p.loss);
    } else if (p.phase == "identity") {
      std::fprintf(stderr, "\rfit: identity from %lld keyframes, step %d/%d   ",
                   static_cast<long long>(std::min<int64_t>(identity_frames, int64_t(faces))), p.step, p.steps);
    } else {
      const double rate = p.frame_seconds > 0 ? double(p.frames_done) / p.frame_seconds : 0;
      std::fprintf(stderr, "\rfit: frame %zu/%zu, %.2f frames/s, ETA %s   ", p.frames_done, p.frames_total, rate,
                   rate > 0 ? clock(double(p.frames_total - p.frames_done) / rate).c_str() : "-");
    }
  };
}

// Every file a batch reads: its photos, videos or frame folders, landmark files, the model,
// the landmark model and the AU prior (empty where not given).
std::vector<std::string> batch_inputs(const FitCommand& o) {
  std::vector<std::string> inputs = o.images;
  inputs.insert(inputs.end(), o.find.landmark_files.begin(), o.find.landmark_files.end());
  inputs.insert(inputs.end(), {o.model, o.find.landmark_model, o.fit.objective.prior_file});
  return inputs;
}

// The destination of one batch, checked first and written as one transaction
// (io/output_folder.h).
std::unique_ptr<io::OutputFolder> batch_output(const FitCommand& o) {
  const std::vector<std::string> inputs = batch_inputs(o);
  // One video or frame folder can be long: its finished windows are kept beside the output
  // (.<name>.partial) so that an interrupted run goes on from there (--resume).
  return std::make_unique<io::OutputFolder>(o.out, o.overwrite, inputs, "fit",
                                            io::Resumable{one_sequence(o.images), o.resume});
}

// What the partial results of a run are checked against before it goes on from them: the
// options given and every input file's size and time (a frame folder's files each).
std::string run_signature(const FitCommand& o) {
  std::string sig = o.options;
  const auto add_file = [&](const fs::path& p) {
    std::error_code ec;
    const auto size = fs::file_size(p, ec);
    const auto when = fs::last_write_time(p, ec).time_since_epoch().count();
    sig += "\n" + p.string() + " " + std::to_string(ec ? 0 : size) + " " + std::to_string(ec ? 0 : when);
  };
  for (const std::string& f : batch_inputs(o)) {
    if (f.empty()) continue;
    std::error_code ec;
    if (!fs::is_directory(f, ec)) {
      add_file(f);
      continue;
    }
    std::vector<fs::path> inside;
    for (const auto& e : fs::directory_iterator(f, ec)) inside.push_back(e.path());
    std::sort(inside.begin(), inside.end());
    for (const fs::path& p : inside) add_file(p);
  }
  return sig;
}

// One batch (the inputs of o.images) fitted into `out`: faces found, fitted window by window,
// every output written, the folder committed. 0, or 2 when some photo or frame failed.
int fit_batch(const FitCommand& o, io::OutputFolder& out, results::FaceFinder& finder, const model::FaceModel& m,
              vk::Context& ctx);
int run_corpus(const FitCommand& o);

// The whole command once its options are parsed.
int run_fit(FitCommand& o) {
  resolve_options(o);
  if (o.corpus) return run_corpus(o);
  const std::unique_ptr<io::OutputFolder> out = batch_output(o);
  // dlib's detector and 100 MB shape predictor load (about 0.2 s of a core) while the face model
  // is read and the device opened; then the image codecs load on the other core. Not at once:
  // the dynamic loader serialises OpenImageIO's 260 libraries and the Vulkan driver's, and the
  // device (0.1 s alone) waited 0.3 s behind them.
  std::future<std::unique_ptr<results::FaceFinder>> finding =
      std::async(std::launch::async, [find = o.find] { return std::make_unique<results::FaceFinder>(find); });
  const model::FaceModel m = model::load_model(o.model);
  vk::Context ctx(context_options(o.dev));
  io::preload_codecs();
  const std::unique_ptr<results::FaceFinder> finder = finding.get();
  return fit_batch(o, *out, *finder, m, ctx);
}

// The record of finished window k in a sequence's partial results.
fs::path window_record(const fs::path& dir, size_t k) {
  char b[48];
  std::snprintf(b, sizeof b, "window_%06zu.json", k);
  return dir / io::kPartialRecords / b;
}
fs::path progress_record(const fs::path& dir) { return dir / io::kPartialRecords / "progress.json"; }

// A sequence's partial results (io::Resumable, kept by fit_batch's checkpoint): its state,
// and the finished windows' records appended to the writer and the focal sources.
fit::SequenceState read_partial(const fs::path& dir, const std::string& signature, results::ResultsWriter& writer,
                                std::vector<std::string>& focal_source, double& write_seconds) {
  const nlohmann::json j = io::read_json_file(progress_record(dir).string(), "partial results");
  if (!j.contains("signature") || j["signature"] != signature)
    throw InputError("fit: the partial results in '" + dir.string() +
                     "' come from another command (other inputs, files or options): rerun that command with "
                     "--resume, or remove the folder to start over");
  try {
    fit::SequenceState s = fit::state_from_json(j.at("sequence"));
    const size_t windows = j.at("windows").get<size_t>();
    for (size_t k = 0; k < windows; ++k) {
      const nlohmann::json w = io::read_json_file(window_record(dir, k).string(), "partial results");
      s.report.windows.push_back(fit::window_from_json(w.at("window")));
      writer.restore(w.at("writer"));
      for (const auto& f : w.at("focal")) focal_source.push_back(f.get<std::string>());
    }
    writer.set_landmark_se(j.at("landmark_se").get<double>());
    write_seconds = j.at("write_seconds").get<double>();
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw InputError("fit: the partial results in '" + dir.string() + "' are damaged (" + e.what() +
                     "): remove the folder to start over");
  }
}

// run(), with a failure's message naming the partial results kept for --resume, if any.
template <typename F>
auto fit_kept(const io::OutputFolder& out, F run) {
  const auto note = [&](const char* what) {
    return std::string(what) + " (the frames finished so far are kept in '" + out.path().string() +
           "': rerun the same command with --resume to go on from there)";
  };
  try {
    return run();
  } catch (const InputError& e) {
    if (out.kept()) throw InputError(note(e.what()));
    throw;
  } catch (const Error& e) {
    if (out.kept()) throw Error(note(e.what()));
    throw;
  }
}

// A sequence's partial results (io::Resumable): an earlier run's taken up (its state, and the
// finished windows' records appended to the writer and focal sources), and after each window
// of this run the new records and the state kept (each window's once).
class PartialResults {
 public:
  PartialResults(const FitCommand& o, io::OutputFolder& out, results::ResultsWriter& writer,
                 std::vector<std::string>& focal_source, double& write_seconds)
      : out_(out),
        writer_(writer),
        focal_(focal_source),
        write_seconds_(write_seconds),
        signature_(out.resumable() ? run_signature(o) : "") {}

  void attach(fit::SequenceOptions& so, size_t frames) {
    if (out_.resumed()) {
      resumed_ = read_partial(out_.path(), signature_, writer_, focal_, write_seconds_);
      so.resume = &resumed_;
      std::fprintf(stderr, "fit: resuming after %zu of %zu frames (the partial results in %s)\n",
                   resumed_.frames_passed, frames, out_.path().c_str());
    }
    kept_windows_ = resumed_.report.windows.size();
    kept_faces_ = writer_.faces();
    if (out_.resumable()) so.checkpoint = [this](const fit::SequenceState& st) { keep(st); };
  }

 private:
  // Each finished window's records once (its report, its outputs' entries), then the state.
  void keep(const fit::SequenceState& st) {
    io::make_folder(out_.path() / io::kPartialRecords, "the partial results");
    for (; kept_windows_ < st.report.windows.size(); ++kept_windows_) {
      const size_t n = st.report.windows[kept_windows_].frames.size();
      io::write_json(window_record(out_.path(), kept_windows_).string(),
                     {{"window", fit::window_to_json(st.report.windows[kept_windows_])},
                      {"writer", writer_.state(kept_faces_, n)},
                      {"focal", std::vector<std::string>(focal_.begin() + long(kept_faces_),
                                                         focal_.begin() + long(kept_faces_ + n))}});
      kept_faces_ += n;
    }
    io::write_json(progress_record(out_.path()).string(), {{"signature", signature_},
                                                           {"sequence", fit::state_to_json(st)},
                                                           {"windows", kept_windows_},
                                                           {"landmark_se", writer_.landmark_se()},
                                                           {"write_seconds", write_seconds_}});
    out_.keep();
  }

  io::OutputFolder& out_;
  results::ResultsWriter& writer_;
  std::vector<std::string>& focal_;
  double& write_seconds_;
  std::string signature_;
  fit::SequenceState resumed_;
  size_t kept_windows_ = 0, kept_faces_ = 0;
};

int fit_batch(const FitCommand& o, io::OutputFolder& out, results::FaceFinder& finder, const model::FaceModel& m,
              vk::Context& ctx) {
  fit::FitOptions fit_options = o.fit;
  // 1. Faces and landmarks of every photo or frame; an image that fails is reported and
  // skipped. Past one window of photos, their pixels are let go and read again in their window.
  results::PreparedInputs in = results::scan_inputs(o.images, o.reading, finder, size_t(o.seq.window), "fit");
  // 2. The fit, a window at a time (trainer/fit/sequence.h). Faces of one photo are different people.
  fit_options.share_identity = !in.several_in_one;
  const std::vector<std::vector<size_t>> windows = results::photo_windows(in, o.seq.window);
  results::ResultsWriter writer(ctx, m, out.path(), o.fit.objective.au_probability);
  std::vector<size_t> loaded;  // the jobs prepared last (their crops and pixels)
  double write_seconds = 0;    // the outputs: pictures, meshes, tables
  std::vector<std::string> camera_source(in.jobs.size()), focal_source;  // per job; per face written
  const auto load = [&](const std::vector<size_t>& frames) {
    next_window(in, loaded, frames, o.reading, o.prep, "fit");
    fit::WindowInputs w;
    w.frames = loaded;
    for (size_t j : loaded) {
      const frontend::PreparedFace& f = in.jobs[j].face;
      w.crops.push_back(f.crop);
      w.landmarks.push_back(f.landmarks);
      w.masks.insert(w.masks.end(), f.mask.begin(), f.mask.end());
    }
    const results::JobCameras cams = results::job_cameras(in, loaded, o.camera, m);
    w.cameras = cams.cameras;
    for (size_t k = 0; k < loaded.size(); ++k) camera_source[loaded[k]] = cams.source[k];
    return w;
  };
  const auto done = [&](const fit::WindowInputs& w, const fit::FitReport& rep, fit::FaceFitter& fitter) {
    const auto t0 = std::chrono::steady_clock::now();
    writer.add(in, w.frames, rep.params, fitter.renderer());
    write_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (size_t j : w.frames) focal_source.push_back(camera_source[j]);
  };
  fit::SequenceOptions seq_options = o.seq;
  if (!o.quiet) seq_options.progress = progress_printer(in.jobs.size(), windows.size() > 1, o.seq.identity_frames);
  // A long sequence's state and outputs are kept after every window (io::Resumable), and an
  // interrupted run's taken up again: the windows it finished are not fitted again.
  PartialResults partial(o, out, writer, focal_source, write_seconds);
  partial.attach(seq_options, in.jobs.size());
  const fit::SequenceReport seq =
      fit_kept(out, [&] { return fit::fit_sequence(ctx, m, windows, fit_options, seq_options, load, done); });
  if (!o.quiet) std::fprintf(stderr, "\n");

  // 3. The run's files.
  const bool shared = fit_options.share_identity && writer.faces() > 1;
  const auto t_finish = std::chrono::steady_clock::now();
  const results::WrittenResults w = writer.finish(in, shared ? &seq.subject : nullptr, o.fit.fit_eta, o.neutral);
  write_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_finish).count();
  const double rmse = w.landmark_rmse_px;
  nlohmann::json report = {
      {"images", o.images},
      {"faces", w.faces},
      {"failures", w.failures},
      {"undecodable_frames", w.undecodable_frames},
      {"shared_identity", shared},
      {"neutral", w.neutral},
      {"landmark_rmse_px", rmse},
      {"landmark_steps", o.fit.landmark_steps},
      {"photo_steps", o.fit.photo_steps},
      {"window", o.seq.window},
      {"au_probability",
       {{"tau", o.fit.objective.au_probability.tau}, {"epsilon", o.fit.objective.au_probability.eps}}},
      {"camera", {{"model", o.camera.resolved()}, {"focal_log_sigma", o.fit.focal_log_sigma}, {"focal", focal_source}}},
      {"prepare_seconds", in.seconds},
      {"seconds", seq.seconds},
      {"write_seconds", write_seconds},
      {"device", ctx.caps().name}};
  report.update(fit_summary(seq));
  io::write_json((out.path() / "report.json").string(), report);
  out.commit();
  std::printf(
      "fit: %zu face(s), %d steps in %.1f s on %s (faces found in %.1f s); landmark RMSE %.2f px%s; results in %s\n",
      writer.faces(), report["steps"].get<int>(), seq.seconds, ctx.caps().name.c_str(), in.seconds, rmse,
      w.undecodable_note().c_str(), o.out.c_str());
  return in.failed.empty() ? 0 : 2;
}

// --corpus: every video of the corpus that is this machine's (--shard) fitted on its own into
// <out>/<name>/, one after the other with one face model and device; a video whose folder is
// already finished is skipped (so a rerun continues a corpus), one that fails is reported and
// the others still run.
int run_corpus(const FitCommand& o) {
  if (!o.find.landmark_files.empty())
    throw InputError("fit --corpus: --landmarks cannot be given for a corpus (each video's faces are detected)");
  const std::vector<CorpusItem> items = corpus_items(o.images);
  const Shard shard = parse_shard(o.shard);
  io::make_folder(o.out, "the corpus's result folders (fit --corpus -o)");
  const model::FaceModel m = model::load_model(o.model);
  vk::Context ctx(context_options(o.dev));
  io::preload_codecs();
  size_t mine = 0, fitted = 0, done = 0, failed = 0, partial = 0;
  for (size_t i = 0; i < items.size(); ++i) {
    if (!shard.mine(i)) continue;
    ++mine;
    FitCommand one = o;
    one.resume = true;  // a video a run before left unfinished goes on from where it stopped
    one.images = {items[i].input};
    one.out = (fs::path(o.out) / items[i].name).string();
    if (finished_result(one.out)) {
      ++done;
      std::printf("fit: %s: done already (%s), skipped\n", items[i].input.c_str(), one.out.c_str());
      continue;
    }
    set_temporal_default(one);
    try {
      const std::unique_ptr<io::OutputFolder> out = batch_output(one);
      results::FaceFinder finder(one.find);
      const int rc = fit_batch(one, *out, finder, m, ctx);
      ++fitted;
      partial += rc != 0;
    } catch (const InputError& e) {
      ++failed;
      std::fprintf(stderr, "auface: error: %s: %s\n", items[i].input.c_str(), e.what());
    }
  }
  std::printf(
      "fit: corpus shard %d/%d: %zu of %zu videos are this shard's: %zu fitted (%zu with failed frames), %zu "
      "done already, %zu failed; results in %s\n",
      shard.k, shard.n, mine, items.size(), fitted, partial, done, failed, o.out.c_str());
  return failed || partial ? 2 : 0;
}

}  // namespace

void add_fit_stage_options(CLI::App& app, fit::FitOptions& f);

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
  add_input_options(*sub, o->reading, "Frames kept per folder or video (default 100; 0: all)");
  sub->add_option("--window", o->seq.window,
                  "Faces fitted together (device memory and time per window); a longer sequence is fitted window "
                  "by window with the identity from --identity-frames keyframes")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--identity-frames", o->seq.identity_frames,
                  "Keyframes, spread over a sequence longer than one window, that the shared identity is fitted to")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--window-photo-steps", o->seq.window_photo_steps,
                  "Photometric steps of each window once the identity is known (they start warm from the frame "
                  "before; default: a third of --photo-steps)")
      ->check(CLI::Range(0, 100000));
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
  add_fit_stage_options(*sub, o->fit);
  sub->add_option("--tau", o->fit.objective.au_probability.tau, "AU threshold tau of Eq. 7 (aus.csv)");
  sub->add_option("--epsilon", o->fit.objective.au_probability.eps, "AU temperature epsilon of Eq. 7 (aus.csv)")
      ->check(positive());
  add_neutral_options(*sub, o->neutral);
  sub->add_flag("--resume", o->resume,
                "Go on from the partial results that an interrupted fit of a video or frame folder left beside "
                "OUTPUT (.<name>.partial: its finished windows); the same command otherwise");
  sub->add_flag("--corpus", o->corpus,
                "Each IMAGE is a video, a folder of videos or a list file (one video or frame folder per line): every "
                "video fitted on its own into OUTPUT/<name>/; finished ones are skipped, so a rerun continues");
  sub->add_option("--shard", o->shard,
                  "With --corpus: this machine's share K/N (video i when i mod N = K, K from 0 to N-1), for a Slurm "
                  "array or GNU parallel")
      ->needs("--corpus");
  sub->add_flag("--quiet", o->quiet, "No progress output");
  sub->callback([o, sub, &action] {
    o->temporal_given = sub->get_option("--w-temporal")->count() > 0;
    // The options as given, but for those that do not change a video's results (the inputs
    // are in the signature file by file; a corpus's own options differ from run to run).
    std::istringstream given(sub->config_to_str(false, false));
    o->options.clear();
    for (std::string line; std::getline(given, line);) {
      bool kept = true;
      for (const char* key : {"resume=", "quiet=", "IMAGE=", "output=", "corpus=", "shard="})
        kept &= line.rfind(key, 0) != 0;
      if (kept) o->options += line + "\n";
    }
    action = [o] { return run_fit(*o); };
  });
}

// The fit's stages: steps, solver, loss weights, bounds and priors (fit::FitOptions).
void add_fit_stage_options(CLI::App& app, fit::FitOptions& f) {
  CLI::App* sub = &app;
  fit::FitOptions* o = &f;
  sub->add_option("--landmark-steps", o->landmark_steps,
                  "Steps of the landmark stage (gauss-newton: at most this many iterations; it stops when converged)")
      ->check(CLI::Range(0, 100000));
  sub->add_option("--landmark-solver", o->landmark_solver,
                  "Landmark stage: gauss-newton (CPU, a few iterations), adam (GPU steps), or auto (gauss-newton "
                  "unless --fit-eta or an AU term asks for adam)")
      ->transform(CLI::CheckedTransformer(fit::landmark_solver_names()));
  sub->add_option("--photo-steps", o->photo_steps, "Steps of the photometric stage")->check(CLI::Range(0, 100000));
  sub->add_option("--lr", o->lr, "Adam learning rate")->check(positive());
  sub->add_option("--w-landmark", o->w_landmark, "Landmark loss weight (pixels^2)")->check(non_negative());
  sub->add_option("--w-photo", o->w_photo, "Photometric loss weight")->check(non_negative());
  sub->add_option("--w-beta", o->w_beta, "Weight of the identity coefficients' L2 term (Eq. 16)")
      ->check(non_negative());
  sub->add_option("--w-alpha", o->w_alpha, "Weight of the AU coefficients' L2 term (Eq. 16)")->check(non_negative());
  sub->add_option("--w-temporal", o->w_temporal,
                  "Weight of the temporal smoothness of the AU intensities over consecutive frames of a video or frame "
                  "folder (photometric stage; default 0.3 for one video or frame folder, else 0; docs/frontend.md)")
      ->check(non_negative());
  sub->add_option("--alpha-min", o->alpha_lower,
                  "Lower bound of the AU intensities alpha (default 0: no AU moves backwards)");
  sub->add_option("--alpha-max", o->alpha_upper, "Upper bound of the AU intensities alpha (default: none)")
      ->check(positive());
  sub->add_option("--landmark-sigma", o->landmark_sigma_px,
                  "Noise of the landmarks, pixels of the fitted crop (sets the landmark stage's identity prior; "
                  "default 1.5 for a detector at --size 224, about 0.5 for exact landmarks)")
      ->check(non_negative());
  sub->add_option("--alpha-sigma", o->alpha_prior_sigma,
                  "Prior width of the AU intensities (template motions): with --landmark-sigma it sets the weight "
                  "of |alpha|^2, so motions within the landmarks' noise stay 0 (default 0.25; 0: --w-alpha alone)")
      ->check(non_negative());
  sub->add_option("--beta-bound", o->beta_bound,
                  "Bound on every identity coefficient, in standard deviations (default 3)")
      ->check(positive());
  sub->add_option("--landmark-weights", o->objective.landmark_weights,
                  "uniform, deep3d (default) or deep3d-inner (deep3d without the jaw contour)")
      ->check(CLI::IsMember({"uniform", "deep3d", "deep3d-inner"}));
  o->landmark_embedding = fit::LandmarkEmbedding::Detector;  // photos' landmarks come from 2D detectors
  sub->add_option("--landmark-embedding", o->landmark_embedding,
                  "Which model vertices the landmarks are: detector (default: where 2D detectors such as dlib put "
                  "them; the jaw contour on the face's outline for each pose) or model (the model's own landmark "
                  "vertices: for landmarks projected from the model, e.g. its renders)")
      ->transform(CLI::CheckedTransformer(fit::landmark_embedding_names()));
  sub->add_flag("--fit-eta", o->fit_eta, "Also fit the AU-blendshape coefficients eta");
  sub->add_option("--w-au-corr", o->w_au_corr, "Weight of the AU-relationship prior term (Eq. 10)")
      ->check(non_negative());
  sub->add_option("--w-deformation", o->w_deformation, "Weight of the deformation-gradient term (Eq. 15)")
      ->check(non_negative());
  sub->add_option("--prior", o->objective.prior_file, "AU prior file (default: the data-free prior)")
      ->check(CLI::ExistingFile);
}

}  // namespace auface::app
