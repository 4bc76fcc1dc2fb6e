#include "fit/sequence.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "error.h"

namespace auface::fit {

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<objective::Stage> without_identity(std::vector<objective::Stage> stages) {
  for (objective::Stage& s : stages)
    s.train.erase(std::remove_if(s.train.begin(), s.train.end(),
                                 [](render::Group g) { return g == render::Group::Beta || g == render::Group::Eta; }),
                  s.train.end());
  return stages;
}

// A warm start for a frame: the parameters of a neighbouring frame (its expression, albedo,
// light and head rotation), the subject's identity, and the scale and position of this
// frame's landmarks (each frame has its own crop).
render::FaceParams warm_start(const model::FaceModel& m, const ops::Center& c, const render::FaceParams& near,
                              const render::FaceParams& subject, const std::vector<float>& landmarks) {
  render::FaceParams p = near;
  p.beta = subject.beta;
  p.eta = subject.eta;
  const std::vector<float> placed = initial_pose(m, c, landmarks);
  for (int i = 3; i < 6; ++i) p.pose[size_t(i)] = placed[size_t(i)];
  return p;
}

// The stages of a window whose identity is known: fit_stages(o) without beta and eta, and
// with photo_steps photometric steps (-1: a third of o's).
std::vector<objective::Stage> window_stages(const FitOptions& o, int photo_steps) {
  if (!o.stages.empty()) return without_identity(o.stages);
  FitOptions c = o;
  c.fit_eta = false;  // eta is the subject's: known, so the landmark stage may use gauss-newton again
  c.photo_steps = photo_steps >= 0 ? photo_steps : (o.photo_steps + 2) / 3;
  return without_identity(fit_stages(c));
}

// o without the temporal term (frames that are not consecutive, or not one subject's).
FitOptions without_temporal(FitOptions o) {
  o.w_temporal = 0;
  for (objective::Stage& s : o.stages) s.weights[objective::Term::Temporal] = 0;
  return o;
}

}  // namespace

WindowInputs select_frames(const WindowInputs& clip, const std::vector<size_t>& frames) {
  WindowInputs w;
  for (size_t f : frames) {
    if (f >= clip.crops.size() || f >= clip.landmarks.size())
      throw InputError("select_frames: frame " + std::to_string(f) + " is past the clip's " +
                       std::to_string(clip.crops.size()));
    const io::Image& crop = clip.crops[f];
    const size_t px = size_t(crop.width * crop.height);
    w.frames.push_back(f);
    w.crops.push_back(crop);
    w.landmarks.push_back(clip.landmarks[f]);
    if (!clip.masks.empty())
      w.masks.insert(w.masks.end(), clip.masks.begin() + long(f * px), clip.masks.begin() + long((f + 1) * px));
    if (!clip.cameras.empty()) w.cameras.push_back(clip.cameras[f]);
  }
  return w;
}

std::vector<std::vector<size_t>> consecutive_windows(size_t frames, int64_t window) {
  if (window < 1) throw InputError("the window must hold at least one frame");
  std::vector<std::vector<size_t>> out;
  for (size_t i = 0; i < frames; ++i) {
    if (i % size_t(window) == 0) out.emplace_back();
    out.back().push_back(i);
  }
  return out;
}

std::vector<size_t> spread_frames(size_t frames, int64_t count) {
  if (count < 1) throw InputError("the identity needs at least one keyframe");
  const size_t k = std::min(frames, size_t(count));
  std::vector<size_t> out;
  for (size_t i = 0; i < k; ++i)
    out.push_back(std::min(frames - 1, size_t(std::floor((double(i) + 0.5) * double(frames) / double(k)))));
  return out;
}

SequenceReport fit_sequence(vk::Context& ctx, const model::FaceModel& m,
                            const std::vector<std::vector<size_t>>& windows, const FitOptions& o,
                            const SequenceOptions& so, const LoadFrames& load, const FramesDone& done) {
  const auto t0 = std::chrono::steady_clock::now();
  size_t total = 0;
  for (const auto& w : windows) total += w.size();
  if (total == 0) throw InputError("fit: the sequence holds no frame");
  SequenceState st;
  if (so.resume) st = *so.resume;
  SequenceReport& rep = st.report;
  const auto checkpoint = [&] {
    if (so.checkpoint) so.checkpoint(st);
  };
  SequenceProgress shown;
  shown.frames_total = total;
  shown.frames_done = st.frames_passed;
  const auto with_progress = [&](FitOptions f) {
    if (so.progress)
      f.progress = [&](int step, int steps, double loss) {
        shown.step = step, shown.steps = steps, shown.loss = loss;
        so.progress(shown);
      };
    return f;
  };
  const ops::Center center = ops::model_center(m.mean, m.landmarks);

  // 1. One subject over several windows: the identity from keyframes spread over all of it.
  const bool identity_pass = o.share_identity && windows.size() > 1;
  if (identity_pass && rep.identity_frames.empty()) {
    const WindowInputs in = load(spread_frames(total, so.identity_frames));
    if (in.frames.empty()) throw InputError("fit: none of the identity's keyframes could be prepared");
    FaceFitter fitter(ctx, m, in.crops, in.landmarks, in.masks);
    if (!in.cameras.empty()) fitter.set_cameras(in.cameras);
    shown.phase = "identity";
    rep.identity = fitter.fit(without_temporal(with_progress(o)));  // the keyframes are not consecutive
    rep.identity_frames = in.frames;
    rep.subject = rep.identity.params[0];
    checkpoint();
  }

  // 2. The windows, in order.
  shown.phase = "frames";
  const auto tf = std::chrono::steady_clock::now();
  const std::vector<objective::Stage> warm_stages = window_stages(o, so.window_photo_steps);
  render::FaceParams& previous = st.previous;  // the last frame fitted (warm start of the next window)
  bool& have_previous = st.have_previous;
  for (size_t wi = st.windows_passed; wi < windows.size(); ++wi) {
    const std::vector<size_t>& frames = windows[wi];
    const WindowInputs in = load(frames);
    if (!in.frames.empty()) {
      FaceFitter fitter(ctx, m, in.crops, in.landmarks, in.masks);
      if (!in.cameras.empty()) fitter.set_cameras(in.cameras);
      // Frames in order: the temporal term runs on from the window before (one subject only).
      FitOptions fo = o.share_identity ? with_progress(o) : without_temporal(with_progress(o));
      fitter.objective().set_temporal_anchor(have_previous && o.share_identity ? previous.alpha : std::vector<float>{});
      if (identity_pass) {
        if (!have_previous) {  // the keyframe nearest the window's first frame
          const auto gap = [&](size_t k) {
            return rep.identity_frames[k] > in.frames[0] ? rep.identity_frames[k] - in.frames[0]
                                                         : in.frames[0] - rep.identity_frames[k];
          };
          size_t best = 0;
          for (size_t k = 1; k < rep.identity_frames.size(); ++k)
            if (gap(k) < gap(best)) best = k;
          previous = rep.identity.params[best];
        }
        std::vector<render::FaceParams> start;
        for (const auto& lm : in.landmarks) start.push_back(warm_start(m, center, previous, rep.subject, lm));
        fitter.set_start(start);
        fo.stages = warm_stages;
      }
      SequenceReport::Window w{in.frames, fitter.fit(fo)};
      if (!identity_pass && o.share_identity) rep.subject = w.fit.params[0];
      previous = w.fit.params.back();
      have_previous = true;
      done(in, w.fit, fitter);
      w.fit.params.clear();
      rep.windows.push_back(std::move(w));
    }
    st.windows_passed = wi + 1;
    st.frames_passed += frames.size();
    checkpoint();
    shown.frames_done += frames.size();
    shown.frame_seconds = since(tf);
    shown.step = shown.steps = 0;
    if (so.progress) so.progress(shown);
  }
  if (rep.windows.empty()) throw InputError("fit: no frame of the sequence could be prepared");
  rep.seconds = since(t0);
  return rep;
}

namespace {

using nlohmann::json;

json params_json(const render::FaceParams& p) {
  return {{"pose", p.pose},   {"beta", p.beta},   {"alpha", p.alpha},  {"eta", p.eta},
          {"delta", p.delta}, {"gamma", p.gamma}, {"camera", p.camera}};
}

const json& member(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) throw InputError(std::string("sequence state: no '") + key + "'");
  return j.at(key);
}

template <typename T>
T get(const json& j, const char* key) {
  try {
    return member(j, key).get<T>();
  } catch (const json::exception&) {
    throw InputError(std::string("sequence state: '") + key + "' has the wrong type");
  }
}

render::FaceParams params_from(const json& j) {
  render::FaceParams p;
  p.pose = get<std::vector<float>>(j, "pose");
  p.beta = get<std::vector<float>>(j, "beta");
  p.alpha = get<std::vector<float>>(j, "alpha");
  p.eta = get<std::vector<float>>(j, "eta");
  p.delta = get<std::vector<float>>(j, "delta");
  p.gamma = get<std::vector<float>>(j, "gamma");
  p.camera = get<std::vector<float>>(j, "camera");
  return p;
}

json report_json(const FitReport& r) {
  json params = json::array(), stages = json::array();
  for (const auto& p : r.params) params.push_back(params_json(p));
  for (const auto& st : r.stages)
    stages.push_back({{"name", st.name}, {"solver", st.solver}, {"steps", st.steps}, {"seconds", st.seconds}});
  return {{"params", params},
          {"landmark_rmse_px", r.landmark_rmse_px},
          {"photo_loss", r.photo_loss},
          {"final_loss", r.final_loss},
          {"seconds", r.seconds},
          {"steps", r.steps},
          {"loss_history", r.loss_history},
          {"final_terms", r.final_terms},
          {"stages", stages}};
}

FitReport report_from(const json& j) {
  FitReport r;
  for (const auto& p : member(j, "params")) r.params.push_back(params_from(p));
  r.landmark_rmse_px = get<double>(j, "landmark_rmse_px");
  r.photo_loss = get<double>(j, "photo_loss");
  r.final_loss = get<double>(j, "final_loss");
  r.seconds = get<double>(j, "seconds");
  r.steps = get<int>(j, "steps");
  r.loss_history = get<std::vector<double>>(j, "loss_history");
  const auto terms = get<std::vector<double>>(j, "final_terms");
  if (terms.size() != r.final_terms.size()) throw InputError("sequence state: 'final_terms' has the wrong length");
  std::copy(terms.begin(), terms.end(), r.final_terms.begin());
  for (const auto& st : member(j, "stages"))
    r.stages.push_back({get<std::string>(st, "name"), get<std::string>(st, "solver"), get<int>(st, "steps"),
                        get<double>(st, "seconds")});
  return r;
}

}  // namespace

json window_to_json(const SequenceReport::Window& w) { return {{"frames", w.frames}, {"fit", report_json(w.fit)}}; }

SequenceReport::Window window_from_json(const json& j) {
  return {get<std::vector<size_t>>(j, "frames"), report_from(member(j, "fit"))};
}

json state_to_json(const SequenceState& s) {
  return {{"identity_frames", s.report.identity_frames},
          {"identity", report_json(s.report.identity)},
          {"subject", params_json(s.report.subject)},
          {"windows_passed", s.windows_passed},
          {"frames_passed", s.frames_passed},
          {"previous", params_json(s.previous)},
          {"have_previous", s.have_previous}};
}

SequenceState state_from_json(const json& j) {
  SequenceState s;
  s.report.identity_frames = get<std::vector<size_t>>(j, "identity_frames");
  s.report.identity = report_from(member(j, "identity"));
  s.report.subject = params_from(member(j, "subject"));
  s.windows_passed = get<size_t>(j, "windows_passed");
  s.frames_passed = get<size_t>(j, "frames_passed");
  s.previous = params_from(member(j, "previous"));
  s.have_previous = get<bool>(j, "have_previous");
  return s;
}

}  // namespace auface::fit
