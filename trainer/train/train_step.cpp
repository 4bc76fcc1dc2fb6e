#include "train/train_step.h"

#include <cmath>

#include "render/face_renderer.h"
#include "vk/context.h"

namespace auface::train {

namespace {
ops::RasterOptions square(int64_t size) {
  ops::RasterOptions o;
  o.width = o.height = size;
  return o;
}
}  // namespace

void normalise_into(const io::Image& img, float* nchw) {
  const float mean[3] = {0.485f, 0.456f, 0.406f}, stdv[3] = {0.229f, 0.224f, 0.225f};
  const int64_t HW = img.width * img.height;
  for (int64_t i = 0; i < HW; ++i)
    for (int c = 0; c < 3; ++c) nchw[c * HW + i] = (img.pixels[size_t(3 * i + c)] - mean[c]) / stdv[c];
}

FaceTrainStep::FaceTrainStep(vk::Context& ctx, const model::FaceModel& m, const nn::ResNetConfig& net, int64_t batch,
                             int64_t size, nn::AdamWOptions optim, objective::ObjectiveOptions objective,
                             vk::Timing timing, objective::AlphaBounds alpha)
    : ctx_(ctx),
      B_(batch),
      size_(size),
      net_(std::make_unique<nn::ResNet>(ctx, net, batch, size, size)),
      head_(ctx, m, size, batch, alpha),
      objective_(ctx, m, batch, square(size), std::move(objective)),
      opt_(ctx, net_->param_count(), net_->decay_end(), optim),
      rec_(ctx, vk::RecorderOptions{timing, 4096, "train step", true}) {
  if (net.extra_inputs != 0 && net.extra_inputs != kLandmarkInputs)
    throw InputError("train: a network's extra input is the 68 landmarks (136 values), not " +
                     std::to_string(net.extra_inputs));
  if (net.outputs != head_.outputs())
    throw InputError("train: the network has " + std::to_string(net.outputs) +
                     " outputs, the face head of this model needs " + std::to_string(head_.outputs()));
  if (net.extra_inputs > 0) lm_reference_ = reference_landmarks(ctx, m, size);
}

std::vector<float> reference_landmarks(vk::Context& ctx, const model::FaceModel& m, int64_t size) {
  ops::RasterOptions ro;
  ro.width = ro.height = size;
  render::FaceRenderer r(ctx, m, 1, ro);
  r.render({render::default_params(m, size)});
  return r.landmarks_2d(0);
}

void landmark_input_into(const std::vector<float>& landmarks, const std::vector<float>& reference, int64_t size,
                         float* out) {
  if (landmarks.size() != size_t(kLandmarkInputs) || reference.size() != size_t(kLandmarkInputs))
    throw InputError("network: the landmark input needs 68 landmarks");
  for (size_t i = 0; i < landmarks.size(); ++i) out[i] = 30.0f * (landmarks[i] - reference[i]) / float(size);
}

nn::ResNetConfig face_network_config(const std::string& arch, int64_t outputs, nn::NormKind norm, bool landmark_input) {
  nn::ResNetConfig c = nn::resnet_config(arch, outputs, norm);
  c.extra_inputs = landmark_input ? kLandmarkInputs : 0;
  return c;
}

void FaceTrainStep::set_batch(const data::Batch& b) {
  const int64_t n = int64_t(b.images.size()), K = objective_.model().au_count(), P = size_ * size_;
  if (n != B_)
    throw InputError("train: a batch of " + std::to_string(n) + " images for a step of " + std::to_string(B_));
  if (int64_t(b.landmarks.size()) != B_) throw InputError("train: one landmark set per image is needed");
  const int64_t N = objective_.target_beta().dim(1);
  std::vector<float> input(size_t(B_ * 3 * P)), rgb, lms, mask, labels, beta(size_t(B_ * N), 0.0f),
      alpha(size_t(objective_.target_alpha().numel()), 0.0f);
  without_shapes_ = -1;
  rgb.reserve(size_t(B_ * 3 * P));
  for (int64_t i = 0; i < B_; ++i) {
    const io::Image& img = b.images[size_t(i)];
    if (img.width != size_ || img.height != size_ || img.channels != 3)
      throw InputError("train: image " + std::to_string(i) + " is " + std::to_string(img.width) + "x" +
                       std::to_string(img.height) + "x" + std::to_string(img.channels) + "; the step needs " +
                       std::to_string(size_) + "x" + std::to_string(size_) + " RGB");
    normalise_into(img, input.data() + i * 3 * P);
    rgb.insert(rgb.end(), img.pixels.begin(), img.pixels.end());
    if (b.landmarks[size_t(i)].size() != size_t(2 * model::kLandmarks))
      throw InputError("train: every image needs 68 landmarks");
    lms.insert(lms.end(), b.landmarks[size_t(i)].begin(), b.landmarks[size_t(i)].end());
    if (size_t(i) < b.masks.size() && !b.masks[size_t(i)].empty()) {
      if (int64_t(b.masks[size_t(i)].size()) != P) throw InputError("train: a skin mask must have size x size values");
      mask.insert(mask.end(), b.masks[size_t(i)].begin(), b.masks[size_t(i)].end());
    } else {
      mask.insert(mask.end(), size_t(P), 1.0f);
    }
    if (size_t(i) < b.au_labels.size() && !b.au_labels[size_t(i)].empty()) {
      if (int64_t(b.au_labels[size_t(i)].size()) != K) throw InputError("train: AU labels need one value per model AU");
      labels.insert(labels.end(), b.au_labels[size_t(i)].begin(), b.au_labels[size_t(i)].end());
    } else {
      labels.insert(labels.end(), size_t(std::max<int64_t>(K, 1)), 9.0f);
    }
    const std::vector<float>* sh = size_t(i) < b.shapes.size() ? &b.shapes[size_t(i)] : nullptr;
    if (sh && !sh->empty()) {
      if (int64_t(sh->size()) != N + K)
        throw InputError("train: ground truth of image " + std::to_string(i) + " has " + std::to_string(sh->size()) +
                         " values; the model needs " + std::to_string(N + K) + " (identity, then AUs)");
      std::copy(sh->begin(), sh->begin() + N, beta.begin() + i * N);
      std::copy(sh->begin() + N, sh->end(), alpha.begin() + i * K);
    } else if (without_shapes_ < 0) {
      without_shapes_ = i;
    }
  }
  Tensor in = net_->input();
  in.upload(input);
  if (net_->config().extra_inputs > 0) {
    std::vector<float> extra(size_t(B_ * kLandmarkInputs));
    for (int64_t i = 0; i < B_; ++i)
      landmark_input_into(size_t(i) < b.input_landmarks.size() ? b.input_landmarks[size_t(i)] : b.landmarks[size_t(i)],
                          lm_reference_, size_, extra.data() + i * kLandmarkInputs);
    Tensor e = net_->extra_input();
    e.upload(extra);
  }
  objective_.images().upload(rgb);
  objective_.landmarks().upload(lms);
  objective_.skin_mask().upload(mask);
  objective_.au_labels().upload(labels);
  objective_.target_beta().upload(beta);
  objective_.target_alpha().upload(alpha);
}

void FaceTrainStep::check_targets(const objective::LossWeights& w) const {
  if (w[objective::Term::Params] > 0 && without_shapes_ >= 0)
    throw InputError("train: the params term needs every image's ground-truth parameters; image " +
                     std::to_string(without_shapes_) + " of the batch has none (a manifest row without \"params\")");
}

void FaceTrainStep::record_forward_backward(vk::Recorder& rec, const objective::LossWeights& w) {
  net_->record_forward(rec, true);
  head_.record_decode(rec, net_->output());
  objective_.record(rec, head_.coefficients(), head_.gradients(), w);
  head_.record_backward(rec, net_->output(), net_->output_grad());
  net_->record_backward(rec);
}

void FaceTrainStep::record(const objective::LossWeights& w) {
  if (has_recording_ && w.w == recorded_.w) return;
  rec_.begin();
  record_forward_backward(rec_, w);
  opt_.record(rec_, net_->weights(), net_->grads());
  net_->record_update_running_stats(rec_, opt_.state());
  rec_.end();
  recorded_ = w;
  has_recording_ = true;
}

StepResult FaceTrainStep::result() const {
  StepResult r;
  r.terms = objective_.values();
  r.loss = objective::Objective::total(r.terms);
  r.optim = opt_.status();
  return r;
}

StepResult FaceTrainStep::run() {
  if (!has_recording_) throw Error("train: record() the step before run()");
  check_targets(recorded_);
  rec_.run();
  const StepResult r = result();
  if (r.optim.last_ok) ++net_->batches_tracked;
  return r;
}

StepResult FaceTrainStep::submit_once(const std::function<void(vk::Recorder&)>& body) {
  vk::Recorder rec(ctx_);
  rec.begin();
  body(rec);
  rec.end();
  rec.run();
  return result();
}

StepResult FaceTrainStep::evaluate(const objective::LossWeights& w) {
  check_targets(w);
  return submit_once([&](vk::Recorder& rec) { record_forward_backward(rec, w); });
}

StepResult FaceTrainStep::predict(const objective::LossWeights& w) {
  check_targets(w);
  return submit_once([&](vk::Recorder& rec) {
    net_->record_forward(rec, false);
    head_.record_decode(rec, net_->output());
    objective_.record(rec, head_.coefficients(), head_.gradients(), w);
  });
}

}  // namespace auface::train
