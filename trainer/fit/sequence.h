#pragma once
// Fitting a sequence (a video, a folder of frames, many photos) in windows, so that time grows
// linearly with its length and memory stays that of one window. One subject: the identity
// (beta, and eta with fit_eta) is estimated once, by a joint fit of keyframes spread over the
// whole sequence (the paper's shared identity), and then held fixed while every window of
// consecutive frames is fitted for its per-frame parameters (pose, alpha, delta, gamma), each
// window warm-started from the last frame of the one before. A sequence that fits in one
// window is one joint fit, as FaceFitter does it. Several people (share_identity off): every
// window is a plain fit of its own faces, each with its own identity.
//
// The frames themselves come from the caller, a window at a time (load), and go back to it
// fitted (done): the caller reads, crops and writes them, so no more than a window of pictures
// is ever held.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fit/fitter.h"
#include "io/image.h"
#include "render/face_renderer.h"
#include "vk/context.h"

namespace auface::fit {

// What the fit takes of some frames of the sequence: their crops, landmarks, skin masks and
// cameras (FaceFitter's inputs). `frames` says which frames they are: the caller may leave out
// a frame it could not prepare (a failed read or crop), and fits go on without it.
struct WindowInputs {
  std::vector<size_t> frames;
  std::vector<io::Image> crops;
  std::vector<std::vector<float>> landmarks;
  std::vector<float> masks;                 // [frames, H, W], or empty: every pixel counts
  std::vector<std::vector<float>> cameras;  // per frame (FaceParams::camera; empty = weak)
};

// The frames `frames` of a clip held whole in memory (frame f = clip's f-th entry): the load
// callback of a caller that has every frame at hand (tests, benchmarks, an in-memory sequence).
WindowInputs select_frames(const WindowInputs& clip, const std::vector<size_t>& frames);

struct SequenceProgress {
  std::string phase;  // "identity" (the keyframes' joint fit) or "frames"
  size_t frames_done = 0, frames_total = 0;
  int step = 0, steps = 0;   // within the fit running now
  double loss = 0;           // its last step's loss
  double frame_seconds = 0;  // wall time of the "frames" phase so far
};

struct SequenceReport;
struct SequenceState;

struct SequenceOptions {
  int64_t window = 8;           // frames fitted together (device memory and time per window)
  int64_t identity_frames = 8;  // keyframes of the identity pass, spread evenly over the sequence
  // Photometric steps of the windows once the identity is known and they start warm from a
  // fitted neighbour; -1: a third of the FitOptions' photo_steps (measured: as accurate as all
  // of them, docs/frontend.md). A sequence in one window is a cold joint fit: FitOptions' steps.
  int window_photo_steps = -1;
  std::function<void(const SequenceProgress&)> progress;
  // Going on from a run that stopped (its state: the identity and the windows it finished, which
  // are not fitted again); and where the state is handed after the identity pass and after each
  // window's `done` (the caller keeps it, e.g. on disk, to resume from).
  const SequenceState* resume = nullptr;
  std::function<void(const SequenceState&)> checkpoint;
};

struct SequenceReport {
  std::vector<size_t> identity_frames;  // the identity pass's keyframes (empty: it did not run)
  FitReport identity;                   // its fit (params: the keyframes')
  struct Window {
    std::vector<size_t> frames;
    FitReport fit;  // params cleared once handed to `done`
  };
  std::vector<Window> windows;
  render::FaceParams subject;  // the shared identity (beta, eta) when one subject
  double seconds = 0;
};

// Where a sequence fit stands: enough to go on from there with the same frames, windows and
// options and get what one uninterrupted run gives, bit for bit.
struct SequenceState {
  SequenceReport report;      // the identity pass (with its keyframes' params) and the windows done (no params)
  size_t windows_passed = 0;  // of the windows given, in order (a window with no frame to fit counts too)
  size_t frames_passed = 0;
  render::FaceParams previous;  // the last frame fitted (the next window's warm start)
  bool have_previous = false;
};
// Its JSON form (every float exact), and back: InputError naming the key when it is not one.
// Without the windows' reports, which grow with the sequence: each window's has a form of its
// own, so that a caller keeping them on disk writes each once (state_from_json gives none).
nlohmann::json state_to_json(const SequenceState& s);
SequenceState state_from_json(const nlohmann::json& j);
nlohmann::json window_to_json(const SequenceReport::Window& w);
SequenceReport::Window window_from_json(const nlohmann::json& j);

// Consecutive windows of at most `window` frames over `frames` frames.
std::vector<std::vector<size_t>> consecutive_windows(size_t frames, int64_t window);
// `count` frames of `frames`, evenly spread (the centres of equal parts), in order.
std::vector<size_t> spread_frames(size_t frames, int64_t count);

using LoadFrames = std::function<WindowInputs(const std::vector<size_t>& frames)>;
using FramesDone = std::function<void(const WindowInputs& in, const FitReport& fit, FaceFitter& fitter)>;

// Fits the frames of `windows` (together, every frame of the sequence once, in order).
// o.share_identity: one subject (identity pass when there is more than one window); else one
// identity per frame. InputError when no frame of a window or of the keyframes could be loaded.
SequenceReport fit_sequence(vk::Context& ctx, const model::FaceModel& m,
                            const std::vector<std::vector<size_t>>& windows, const FitOptions& o,
                            const SequenceOptions& so, const LoadFrames& load, const FramesDone& done);

}  // namespace auface::fit
