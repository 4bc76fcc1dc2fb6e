#include "render/face_renderer.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "ops/assemble.h"
#include "vk/context.h"

namespace auface::render {

FaceRenderer::FaceRenderer(vk::Context& ctx, const model::FaceModel& m, int64_t batch, ops::RasterOptions raster)
    : FaceRenderer(ctx, m, model::upload_model(ctx, m), batch, raster) {}

FaceRenderer::FaceRenderer(vk::Context& ctx, const model::FaceModel& m, model::DeviceModel dm, int64_t batch,
                           ops::RasterOptions raster)
    : ctx_(ctx),
      model_(m),
      dm_(std::move(dm)),
      topo_(ops::make_vertex_triangles(ctx, m.triangles, m.vertices)),
      raster_(raster),
      center_(ops::model_center(m.mean, m.landmarks)),
      B_(batch) {
  const int64_t B = batch, V = dm_.V, H = raster.height, W = raster.width;
  if (batch < 1) throw InputError("FaceRenderer: the batch must hold at least one face");
  if (dm_.V != m.vertices || dm_.N != m.identity_modes() || dm_.M != m.expression_shapes() || dm_.K != m.au_count() ||
      dm_.A != m.albedo_modes() || dm_.T != m.triangle_count())
    throw InputError("FaceRenderer: the device model is not model '" + m.name + "' (its sizes differ)");
  layout_ = coefficient_layout(ctx, m, B);
  flat_ = Tensor::empty(ctx, {layout_.size}, DType::f32, "coefficients");
  flat_.fill(0.0f);  // the padding between groups too
  const Coefficients c = Coefficients::views(flat_, layout_);
  pose = c.pose, beta = c.beta, eta = c.eta, alpha = c.alpha, delta = c.delta, gamma = c.gamma;
  camera = Tensor::empty(ctx, {B, ops::kCameraParams}, DType::f32, "cameras");
  camera.fill(0.0f);
  kappa_.assign(size_t(B), 0.0f);
  lm_vertices_.assign(size_t(B), m.landmarks);
  S = Tensor::empty(ctx, {B, V, 3}, DType::f32, "S");
  X = Tensor::empty(ctx, {B, V, 3}, DType::f32, "X");
  Xw = Tensor::empty(ctx, {B, V, 3}, DType::f32, "X, weak frame");
  face_normals = ops::make_face_normals(ctx, B, topo_);
  normals = Tensor::empty(ctx, {B, V, 3}, DType::f32, "normals");
  colors = Tensor::empty(ctx, {B, V, 3}, DType::f32, "vertex colours");
  zbuf = Tensor::empty(ctx, {B, H, W}, DType::u64, "zbuf");
  rast = Tensor::empty(ctx, {B, H, W, 4}, DType::f32, "rast");
  rgb = Tensor::empty(ctx, {B, H, W, 3}, DType::f32, "rendered");
  for (int64_t b = 0; b < B; ++b) set_params(b, default_params(m, std::max(H, W)));
}

void FaceRenderer::set_params(int64_t b, const FaceParams& p) {
  if (b < 0 || b >= B_) throw Error("FaceRenderer: image " + std::to_string(b) + " is outside the batch");
  auto put = [&](const Tensor& t, const std::vector<float>& v, const char* what) {
    const int64_t n = t.numel() / B_;
    if (static_cast<int64_t>(v.size()) != n)
      throw InputError(std::string("render parameters: '") + what + "' has " + std::to_string(v.size()) +
                       " values, the model needs " + std::to_string(n));
    t.view(b * n, {n}).upload(v);
  };
  put(pose, p.pose, "pose");
  put(beta, p.beta, "beta");
  put(alpha, p.alpha, "alpha");
  put(eta, p.eta, "eta");
  put(delta, p.delta, "delta");
  put(gamma, p.gamma, "gamma");
  set_camera(b, p.camera);
}

void FaceRenderer::set_camera(int64_t b, const std::vector<float>& cam) {
  if (b < 0 || b >= B_) throw Error("FaceRenderer: image " + std::to_string(b) + " is outside the batch");
  if (!cam.empty() && (cam.size() != size_t(ops::kCameraParams) || !(cam[0] >= 0) || !std::isfinite(cam[0]) ||
                       !std::isfinite(cam[1]) || !std::isfinite(cam[2])))
    throw InputError("render parameters: a camera is (1 / focal length >= 0, px, py), finite");
  const std::vector<float> row = cam.empty() ? std::vector<float>(ops::kCameraParams, 0.0f) : cam;
  camera.view(b * ops::kCameraParams, {ops::kCameraParams}).upload(row);
  kappa_[size_t(b)] = row[0];
}

bool FaceRenderer::perspective() const {
  for (float k : kappa_)
    if (k != 0.0f) return true;
  return false;
}

void FaceRenderer::set_assembly(const model::DeviceModel* dm, const Tensor& dm_eta) {
  assembly_dm_ = dm;
  assembly_eta_ = dm ? dm_eta : Tensor();
}

void FaceRenderer::record(vk::Recorder& rec, const Coefficients& c) {
  if (assembly_dm_)
    ops::assemble_forward(rec, *assembly_dm_, c.beta, assembly_eta_, c.alpha, S);
  else
    ops::assemble_forward(rec, dm_, c.beta, c.eta, c.alpha, S);
  ops::project_forward(rec, c.pose, camera, S, center_, X);
  if (perspective()) ops::weak_frame_forward(rec, camera, X, Xw);
  ops::normals_forward(rec, topo_, normal_positions(), face_normals, normals, ops::NormalFrame::CameraFromImage);
  ops::shade_forward(rec, {dm_.albedo_mean, dm_.albedo_basis, c.delta, c.gamma, normals}, colors);
  ops::rasterize(rec, X, dm_.triangles, raster_, zbuf, rast);
  ops::interpolate(rec, colors, rast, dm_.triangles, rgb);
}

void FaceRenderer::render(const std::vector<FaceParams>& params) {
  for (size_t b = 0; b < params.size(); ++b) set_params(static_cast<int64_t>(b), params[b]);
  vk::Recorder rec(ctx_);
  rec.begin();
  record(rec);
  rec.end();
  rec.run();
}

io::Image FaceRenderer::image(int64_t b, const std::vector<float>& background) const {
  const int64_t H = raster_.height, W = raster_.width;
  const auto px = rgb.slice(b, b + 1).download<float>();
  const auto cov = coverage(b);
  io::Image img{W, H, 3, std::vector<float>(size_t(W * H * 3))};
  for (int64_t i = 0; i < W * H; ++i)
    for (int c = 0; c < 3; ++c) img.pixels[3 * i + c] = cov[i] > 0 ? px[3 * i + c] : background[c];
  return img;
}

std::vector<float> FaceRenderer::coverage(int64_t b) const {
  const auto r = rast.slice(b, b + 1).download<float>();
  std::vector<float> c(r.size() / 4);
  for (size_t i = 0; i < c.size(); ++i) c[i] = r[4 * i + 3] > 0 ? 1.0f : 0.0f;
  return c;
}

std::vector<float> FaceRenderer::shape(int64_t b) const { return S.slice(b, b + 1).download<float>(); }

std::vector<float> FaceRenderer::landmarks_2d(int64_t b) const {
  const auto x = X.slice(b, b + 1).download<float>();
  std::vector<float> out;
  for (uint32_t l : landmark_vertices(b)) out.insert(out.end(), {x[3 * l], x[3 * l + 1]});
  return out;
}

void FaceRenderer::set_landmark_vertices(int64_t b, const std::vector<uint32_t>& vertices) {
  if (b < 0 || b >= B_) throw Error("FaceRenderer: image " + std::to_string(b) + " is outside the batch");
  if (vertices.size() != model_.landmarks.size())
    throw InputError("FaceRenderer: " + std::to_string(vertices.size()) + " landmark vertices given, " +
                     std::to_string(model_.landmarks.size()) + " needed");
  for (uint32_t v : vertices)
    if (int64_t(v) >= model_.vertices)
      throw InputError("FaceRenderer: landmark vertex " + std::to_string(v) + " is not in model '" + model_.name + "'");
  lm_vertices_[size_t(b)] = vertices;
}

}  // namespace auface::render
