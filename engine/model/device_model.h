#pragma once
// The face model on the device, in the layout the assembly kernels read (face_model.h):
// bases mode-major [modes, V, 3], masks [K, V], all f32; topology and indices u32. One
// arena holds every tensor (one allocation, 16-byte aligned views); each tensor must fit
// one storage-buffer binding (maxStorageBufferRange, 128 MiB on lavapipe).
#include "model/face_model.h"
#include "tensor.h"

namespace auface::model {

struct DeviceModel {
  std::unique_ptr<vk::Arena> arena;
  int64_t V = 0, N = 0, M = 0, K = 0, T = 0, A = 0;
  Tensor mean, id_basis, id_sigma, exp_basis;
  Tensor au_masks, au_templates, au_template_weights, template_neutral;
  Tensor triangles, landmarks, face_region;
  Tensor albedo_mean, albedo_basis;
};

DeviceModel upload_model(vk::Context& ctx, const FaceModel& m);

}  // namespace auface::model
