#pragma once
// The face model on the device, in the layout the assembly and shading kernels read: the
// shape and albedo bases mode-major [modes, Vp, 3] (an albedo basis of per-channel scalar
// fields as those fields, [A / 3, Vp]: channel_shared_fields) and the AU masks [K, Vp], where Vp = V rounded up to a multiple
// of 4 and the extra vertices are zero, so every mode's row starts 16-byte aligned and the
// kernels read 4 vertices (12 floats) as 3 vec4 (on lavapipe a load instruction costs about
// the same for a float and a vec4). Everything else keeps face_model.h's layout (means [V,3],
// templates [K,V,3]), all f32; topology and indices u32. One
// arena holds every tensor (one allocation, 16-byte aligned views); each tensor must fit
// one storage-buffer binding (maxStorageBufferRange, 128 MiB on lavapipe).
#include "model/face_model.h"
#include "tensor.h"

namespace auface::model {

struct DeviceModel {
  std::unique_ptr<vk::Arena> arena;
  int64_t V = 0, Vp = 0, N = 0, M = 0, K = 0, T = 0, A = 0;  // Vp = padded_vertices(V)
  Tensor mean, id_basis, id_sigma, exp_basis;
  Tensor au_masks, au_templates, au_template_weights, template_neutral;
  Tensor triangles, landmarks, face_region;
  Tensor albedo_mean, albedo_basis;
};

DeviceModel upload_model(vk::Context& ctx, const FaceModel& m);
// A second handle on d's tensors (no copy, no upload: the tensors keep d's memory alive), e.g.
// for another renderer of the same model; replace a tensor in it to vary one part (the
// albedo of a grey shape picture).
DeviceModel share_device_model(const DeviceModel& d);

// The scalar fields E [A / 3, V] of an albedo basis [A, V, 3] whose mode 3f + ch is E[f] in
// channel ch and zero in the other two (exactly), e.g. ICT's Laplacian eigenbasis; empty when
// the basis is not of that form (a PCA albedo such as BFM's).
std::vector<float> channel_shared_fields(const std::vector<float>& basis, int64_t A, int64_t V);

// V rounded up to a multiple of 4 (the bases' vertex stride on the device).
constexpr int64_t padded_vertices(int64_t V) { return (V + 3) & ~int64_t(3); }
// [modes, V, width] -> [modes, padded_vertices(V), width], zero-filled; with `rows` given,
// only those vertices (in that order) are kept first (a sub-model, e.g. the landmarks).
std::vector<float> pad_vertex_rows(const std::vector<float>& src, int64_t modes, int64_t V, int64_t width,
                                   const std::vector<uint32_t>& rows = {});

}  // namespace auface::model
