#include "nn/train_step.h"

namespace auface::nn {

RegressionStep::RegressionStep(vk::Context& ctx, ResNet& net, AdamW& opt, vk::Timing timing)
    : net_(net), opt_(opt), rec_(ctx, vk::RecorderOptions{timing, 4096, "regression step", true}) {
  if (opt.size() != net.param_count()) throw Error("regression step: optimizer and network sizes differ");
  targets_ = Tensor::empty(ctx, net.output().shape(), DType::f32, "targets");
  targets_.fill(0.0f);
  loss_ = Tensor::empty(ctx, {1}, DType::f32, "loss");
  rec_.begin();
  net.record_forward(rec_, true);
  mse_loss(rec_, net.output(), targets_, 1.0f, net.output_grad(), loss_);
  net.record_backward(rec_);
  opt.record(rec_, net.weights(), net.grads());
  net.record_update_running_stats(rec_, opt.state());
  rec_.end();
}

float RegressionStep::run() {
  rec_.run();
  if (opt_.status().last_ok) ++net_.batches_tracked;
  return loss_.download<float>()[0];
}

}  // namespace auface::nn
