#pragma once
// One recorded training step of a ResNet regressing targets with an MSE loss: forward in
// training mode, loss and its gradient, backward, AdamW (clipping, NaN guard), running
// statistics. Recorded once into one command buffer and resubmitted: the host uploads the
// batch, submits, and reads the loss and the optimiser's status.
#include "nn/optim.h"
#include "nn/resnet.h"
#include "vk/recorder.h"

namespace auface::nn {

class RegressionStep {
 public:
  RegressionStep(vk::Context& ctx, ResNet& net, AdamW& opt, vk::Timing timing = vk::Timing::None);
  const Tensor& targets() const { return targets_; }  // f32[B, outputs], written by the caller
  // Runs one step; returns the loss (before the update). Counts the batch for the network's
  // num_batches_tracked when the step was applied.
  float run();
  vk::Recorder& recorder() { return rec_; }

 private:
  ResNet& net_;
  AdamW& opt_;
  Tensor targets_, loss_;
  vk::Recorder rec_;
};

}  // namespace auface::nn
