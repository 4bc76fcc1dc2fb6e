#pragma once
// The forward rendering chain for a batch of faces, recorded into one command buffer:
//   assemble (Eq. 3, 5, 6) -> project (Eq. 11) -> camera-frame normals -> albedo + SH
//   shading (Eq. 2, Sec. 3.2) -> rasterize -> interpolate the vertex colours.
// Parameters per image: render/face_params.h.
#include <nlohmann/json_fwd.hpp>
#include <vector>

#include "io/image.h"
#include "model/device_model.h"
#include "ops/normals.h"
#include "ops/project.h"
#include "ops/raster.h"
#include "ops/shade.h"
#include "render/coefficients.h"
#include "render/face_params.h"
#include "vk/recorder.h"

namespace auface::render {

class FaceRenderer {
 public:
  FaceRenderer(vk::Context& ctx, const model::FaceModel& m, int64_t batch, ops::RasterOptions raster);
  // With a model already on the device (e.g. model::share_device_model of another renderer's):
  // no second upload. Its sizes must be m's (InputError otherwise).
  FaceRenderer(vk::Context& ctx, const model::FaceModel& m, model::DeviceModel dm, int64_t batch,
               ops::RasterOptions raster);
  void set_params(int64_t b, const FaceParams& p);  // host upload (before the submission)
  // Image b's camera alone (FaceParams::camera; empty = weak perspective). A recording holds the
  // chain of the cameras set before it: with any pinhole it computes the normals in the weak
  // frame (ops::weak_frame_forward), which a weak-perspective batch skips.
  void set_camera(int64_t b, const std::vector<float>& camera);
  bool perspective() const;
  // The positions the normals are computed from: X, or its weak frame Xw with a pinhole.
  const Tensor& normal_positions() const { return perspective() ? Xw : X; }
  // Records the chain from the renderer's own coefficients, or from another buffer's views
  // (the fit's, the network head's) with the same batch; reads back nothing.
  void record(vk::Recorder& rec) { record(rec, coefficients()); }
  void record(vk::Recorder& rec, const Coefficients& c);
  // A stand-in for the assembly: record() assembles S from (dm, eta) instead of the renderer's
  // model and the coefficients' eta (train::Objective::freeze_eta: the AU blendshapes of a fixed
  // eta, materialised). nullptr restores the renderer's own. Read when a chain is recorded.
  void set_assembly(const model::DeviceModel* dm, const Tensor& dm_eta);
  void render(const std::vector<FaceParams>& params);  // set + record + submit + wait

  // Results of the last submission.
  io::Image image(int64_t b, const std::vector<float>& background = {0, 0, 0}) const;
  std::vector<float> coverage(int64_t b) const;      // [H, W] in {0, 1}
  std::vector<float> shape(int64_t b) const;         // S [V, 3], model units
  std::vector<float> landmarks_2d(int64_t b) const;  // [68, 2] pixels, of landmark_vertices(b)
  // The model vertex of each of image b's 68 landmarks: the model's landmarks until set (a fit
  // whose jaw contour follows the silhouette sets each image's own, model/contour.h).
  void set_landmark_vertices(int64_t b, const std::vector<uint32_t>& vertices);
  const std::vector<uint32_t>& landmark_vertices(int64_t b) const { return lm_vertices_.at(size_t(b)); }
  const model::DeviceModel& device_model() const { return dm_; }
  const ops::VertexTriangles& topology() const { return topo_; }
  const ops::Center& center() const { return center_; }
  const CoefficientLayout& layout() const { return layout_; }
  Coefficients coefficients() const { return Coefficients{pose, beta, eta, alpha, delta, gamma}; }
  const Tensor& coefficient_buffer() const { return flat_; }  // f32[layout().size]
  int64_t batch() const { return B_; }

  // Device tensors, for the training chain that extends this one: the coefficients (views of
  // coefficient_buffer()), the cameras (f32[B,3], ops/project.h; zeros = weak perspective, set by
  // set_params) and the chain's outputs of the last recording (face_normals f32[B,T,3]: the
  // normals' first pass, which their backward reads).
  Tensor beta, alpha, eta, pose, delta, gamma, camera, S, X, Xw, face_normals, normals, colors, zbuf, rast, rgb;

 private:
  vk::Context& ctx_;
  const model::FaceModel& model_;
  model::DeviceModel dm_;
  ops::VertexTriangles topo_;
  ops::RasterOptions raster_;
  ops::Center center_;
  int64_t B_;
  CoefficientLayout layout_;
  Tensor flat_;
  std::vector<float> kappa_;                         // the cameras' 1 / focal length, on the host
  std::vector<std::vector<uint32_t>> lm_vertices_;   // [B][68]
  const model::DeviceModel* assembly_dm_ = nullptr;  // set_assembly
  Tensor assembly_eta_;
};

}  // namespace auface::render
