#include "nn/elementwise.h"

#include "nn/layer_util.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

namespace {

void eltwise(vk::Recorder& rec, uint32_t mode, const Tensor& a, const Tensor& b, const Tensor& y, const char* label) {
  for (const Tensor* t : {&a, &b, &y})
    if (!t->defined() || t->dtype() != DType::f32 || t->numel() != y.numel())
      throw InputError(std::string(label) + ": " + t->describe() + " must be f32 with " + std::to_string(y.numel()) +
                       " elements like " + y.describe());
  struct Push {
    uint32_t n, mode;
  };
  rec.dispatch(rec.context().kernel("elementwise"), {a, b, y}, Push{u32(y.numel()), mode},
               vk::groups_1d(rec.context(), ceil_div(y.numel(), 1024)), label);
}

}  // namespace

void relu(vk::Recorder& rec, const Tensor& x, const Tensor& y) { eltwise(rec, 0, x, x, y, "relu"); }
void add_relu(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y) {
  eltwise(rec, 1, a, b, y, "add_relu");
}
void add(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y) { eltwise(rec, 2, a, b, y, "add"); }
void relu_backward(vk::Recorder& rec, const Tensor& dy, const Tensor& y, const Tensor& dx) {
  eltwise(rec, 3, dy, y, dx, "relu_backward");
}
void accumulate(vk::Recorder& rec, const Tensor& x, const Tensor& y) { eltwise(rec, 4, x, x, y, "accumulate"); }

}  // namespace auface::nn
