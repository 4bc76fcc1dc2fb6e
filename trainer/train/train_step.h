#pragma once
// One training step of the AU-aware regressor (paper Sec. 3.3): the ResNet encoder in training
// mode -> the face head's decode into coefficients -> the shared objective (render chain, the
// stage's loss terms, backward to the coefficients) -> the head's backward -> the ResNet's
// backward -> AdamW (global-norm clipping, NaN/Inf guard) -> running statistics. Recorded once
// per stage (its loss weights) and resubmitted; the host uploads a batch, submits, and reads the
// loss terms and the optimiser's status.
#include <array>
#include <functional>
#include <memory>
#include <vector>

#include "data/batch.h"
#include "io/image.h"
#include "io/safetensors.h"
#include "nn/optim.h"
#include "nn/resnet.h"
#include "objective/head.h"
#include "objective/objective.h"

namespace auface::train {

// ImageNet normalisation (torchvision's): (rgb - mean) / std per channel, NCHW.
void normalise_into(const io::Image& img, float* nchw);

// The network's landmark input (network.landmarks; not in the paper): the crop's 68 landmarks
// as offsets from the mean face's (reference_landmarks), 30 * offset / size, x then y of each;
// appended to the pooled image features before the last layer (nn::ResNetConfig::extra_inputs).
// The front end finds these landmarks for every photo anyway (its alignment needs them). In
// these units a pose moves an input by up to about 1 and an identity mode by about 0.1-0.3, so
// the last layer's zero-initialised weights reach the needed size in a few hundred AdamW steps.
// How the scale 30 was chosen: docs/training.md, "The landmark input".
constexpr int64_t kLandmarkInputs = 2 * model::kLandmarks;
// The mean face's landmarks at the face head's base pose (render::default_params) in a
// size x size crop: [68, 2] pixels.
std::vector<float> reference_landmarks(vk::Context& ctx, const model::FaceModel& m, int64_t size);
void landmark_input_into(const std::vector<float>& landmarks, const std::vector<float>& reference, int64_t size,
                         float* out);

// The regressor's network: arch and norm by name ("batch" / "group"), the face head's outputs,
// and the landmark input or not (as the config and a checkpoint's metadata give them).
nn::ResNetConfig face_network_config(const std::string& arch, int64_t outputs, nn::NormKind norm, bool landmark_input);

struct StepResult {
  std::array<double, objective::kTerms> terms{};
  double loss = 0;        // their sum
  nn::OptimStatus optim;  // after the step (skipped steps: last_ok = false)
};

class FaceTrainStep {
 public:
  FaceTrainStep(vk::Context& ctx, const model::FaceModel& m, const nn::ResNetConfig& net, int64_t batch, int64_t size,
                nn::AdamWOptions optim, objective::ObjectiveOptions objective = {},
                vk::Timing timing = vk::Timing::None, objective::AlphaBounds alpha = {});
  // Uploads a batch (the network's input and the objective's targets). InputError on a wrong
  // count or size.
  void set_batch(const data::Batch& b);
  // Records the step with these loss weights (again only when they change).
  void record(const objective::LossWeights& w);
  StepResult run();
  // The objective's value and the parameter gradient with the current weights, without a
  // step (for gradient checks): forward, objective, backward only.
  StepResult evaluate(const objective::LossWeights& w);
  // Inference: the network in evaluation mode (running statistics), the head's decode, and the
  // objective's terms w on the current batch; the prediction stays in head().coefficients()
  // and the render in objective().renderer() (with the image term).
  StepResult predict(const objective::LossWeights& w);

  nn::ResNet& net() { return *net_; }
  objective::FaceHead& head() { return head_; }
  nn::AdamW& optimizer() { return opt_; }
  objective::Objective& objective() { return objective_; }
  vk::Recorder& recorder() { return rec_; }  // the recorded step (timings with a Timing option)
  int64_t batch() const { return B_; }
  int64_t size() const { return size_; }

 private:
  void record_forward_backward(vk::Recorder& rec, const objective::LossWeights& w);
  void check_targets(const objective::LossWeights& w) const;  // InputError: params term without ground truth
  StepResult result() const;  // the terms and the optimiser's status of the last submission
  StepResult submit_once(const std::function<void(vk::Recorder&)>& body);
  vk::Context& ctx_;
  int64_t B_, size_;
  std::unique_ptr<nn::ResNet> net_;
  objective::FaceHead head_;
  objective::Objective objective_;
  nn::AdamW opt_;
  vk::Recorder rec_;
  objective::LossWeights recorded_{};
  bool has_recording_ = false;
  int64_t without_shapes_ = -1;
  std::vector<float>
      lm_reference_;  // reference_landmarks (with the landmark input)  // the first image of the batch without ground truth (-1: none)
};

}  // namespace auface::train
