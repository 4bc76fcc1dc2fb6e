#include "train/predictor.h"

#include <algorithm>
#include <chrono>

#include "error.h"
#include "nn/checkpoint.h"
#include "train/train_step.h"

namespace auface::train {

Predictor::Predictor(vk::Context& ctx, const model::FaceModel& m, const std::string& checkpoint,
                     const CheckpointInfo& info, int64_t batch)
    : size_(info.size),
      B_(batch),
      head_(ctx, m, size_, batch, info.alpha),
      net_(ctx, face_network_config(info.arch, head_.outputs(), info.norm, info.landmarks), batch, size_, size_),
      rec_(ctx) {
  nn::load_checkpoint(checkpoint, net_, nullptr);
  if (net_.config().extra_inputs > 0) lm_reference_ = reference_landmarks(ctx, m, size_);
  rec_.begin();
  net_.record_forward(rec_, false);
  head_.record_decode(rec_, net_.output());
  rec_.end();
}

std::vector<render::FaceParams> Predictor::predict(const std::vector<const frontend::PreparedFace*>& faces) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& l = head_.layout();
  const bool lm = net_.config().extra_inputs > 0;
  std::vector<render::FaceParams> out;
  for (size_t first = 0; first < faces.size(); first += size_t(B_)) {
    std::vector<float> input(size_t(B_ * 3 * size_ * size_)), extra(lm ? size_t(B_ * kLandmarkInputs) : 0);
    for (int64_t i = 0; i < B_; ++i) {
      const frontend::PreparedFace& face = *faces[std::min(faces.size() - 1, first + size_t(i))];
      if (face.crop.width != size_)
        throw Error("reconstruct: crops of " + std::to_string(face.crop.width) + " for a network of " +
                    std::to_string(size_));
      normalise_into(face.crop, input.data() + i * 3 * size_ * size_);
      if (lm) landmark_input_into(face.landmarks, lm_reference_, size_, extra.data() + i * kLandmarkInputs);
    }
    Tensor x = net_.input();
    x.upload(input);
    if (lm) {
      Tensor e = net_.extra_input();
      e.upload(extra);
    }
    rec_.run();
    const auto flat = head_.params().download<float>();
    for (int64_t i = 0; i < B_ && first + size_t(i) < faces.size(); ++i) {
      auto row = [&](render::Group g) {
        const int64_t w = l.width_of(g), o = l.offset_of(g) + i * w;
        return std::vector<float>(flat.begin() + o, flat.begin() + o + w);
      };
      using render::Group;
      out.push_back(render::FaceParams{row(Group::Pose), row(Group::Beta), row(Group::Alpha), row(Group::Eta),
                                       row(Group::Delta), row(Group::Gamma)});
    }
  }
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  images_ += faces.size();
  return out;
}

double Predictor::images_per_s() const { return double(images_) / std::max(1e-9, seconds_); }

}  // namespace auface::train
