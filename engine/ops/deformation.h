#pragma once
// Deformation-gradient loss L_G (paper Eq. 15): per AU k and triangle t, the deformation
// gradient of the subject's AU blendshape (S_neu + B_au[k] against S_neu) against the
// template's (B_neu^0 + B_au^0[k] against B_neu^0):
//   L_G = lambda / (B T) sum_b sum_k sum_t sqrt(|G_sub - G_tmpl|_F^2 + 1e-12)
// (Frobenius norm per triangle, summed over triangles and AUs, averaged over triangles and
// images). Gradients ADDED to beta (through S_neu) and eta (through B_au). Kernels
// shaders/dg*.comp; template gradients are computed once on the host.
#include <vector>

#include "model/device_model.h"
#include "ops/normals.h"
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

struct DgTemplate {
  Tensor G0;  // f32[K,T,9], 3x3 column-major
  int64_t K = 0, T = 0;
};
DgTemplate make_dg_template(vk::Context& ctx, const model::FaceModel& m);

struct DgScratch {
  Tensor Sneu, Bau, terms, grad, gBau, gSneu, sum;  // gBau: W_k dL/dB_au [B,K,Vp,3] (padded)
};
DgScratch make_dg_scratch(vk::Context& ctx, const model::DeviceModel& dm, int64_t B);

// The model side of the term: the bases and masks, the vertex-triangle table, the templates' gradients.
struct DgModel {
  const model::DeviceModel& dm;
  const VertexTriangles& topo;
  const DgTemplate& tmpl;
};
void deformation_loss(vk::Recorder& rec, const DgModel& model, const Tensor& beta, const Tensor& eta, float lambda,
                      const Tensor& gbeta, const Tensor& geta, const Tensor& loss, const DgScratch& s);

namespace ref {
// Deformation gradients of `deformed` against `source` per triangle (row-major 3x3).
std::vector<double> deformation_gradients(const std::vector<double>& source, const std::vector<double>& deformed,
                                          const std::vector<uint32_t>& tris);
// The loss and its gradients for the model's AUs; beta [B,N], eta [B,K,M].
double deformation_loss(const model::FaceModel& m, int64_t B, const std::vector<double>& beta,
                        const std::vector<double>& eta, double lambda, std::vector<double>& gbeta,
                        std::vector<double>& geta);
}  // namespace ref

}  // namespace auface::ops
