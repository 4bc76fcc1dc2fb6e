#include "render/face_renderer.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "ops/assemble.h"
#include "vk/context.h"

namespace auface::render {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::vector<float> floats(const nlohmann::json& j, const std::string& key, size_t n) {
  if (!j.is_array()) throw InputError("params: '" + key + "' must be a list of " + std::to_string(n) + " numbers");
  std::vector<float> v;
  for (const auto& x : j) {
    if (x.is_array())
      for (const auto& y : x) v.push_back(y.get<float>());
    else
      v.push_back(x.get<float>());
  }
  if (v.size() != n)
    throw InputError("params: '" + key + "' has " + std::to_string(v.size()) + " values; the model needs " +
                     std::to_string(n));
  for (float x : v)
    if (!std::isfinite(x)) throw InputError("params: '" + key + "' holds a NaN or infinite value");
  return v;
}

float number(const nlohmann::json& j, const std::string& key, float fallback) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number()) throw InputError("params: 'pose." + key + "' must be a number");
  const float v = j[key].get<float>();
  if (!std::isfinite(v)) throw InputError("params: 'pose." + key + "' is not finite");
  return v;
}
}  // namespace

FaceParams default_params(const model::FaceModel& m, int64_t size) {
  FaceParams p;
  float lo = 1e30f, hi = -1e30f;  // face height from the landmarks (brows to chin)
  for (uint32_t l : m.landmarks) {
    lo = std::min(lo, m.mean[3 * l + 1]);
    hi = std::max(hi, m.mean[3 * l + 1]);
  }
  const float extent = std::max(hi - lo, 1e-3f);
  p.pose = {0, 0, 0, 0.6f * float(size) / extent, 0.5f * float(size), 0.5f * float(size)};
  p.beta.assign(m.identity_modes(), 0.0f);
  p.alpha.assign(m.au_count(), 0.0f);
  p.eta = m.au_template_weights;
  p.delta.assign(m.albedo_modes(), 0.0f);
  const auto sh = ops::neutral_sh();
  for (int ch = 0; ch < 3; ++ch) {
    for (int k = 0; k < 9; ++k) p.gamma.push_back(sh[k] * (k == 0 ? 0.8f : 0.0f));
    p.gamma[ch * 9 + 2] = 0.5f * sh[0];  // light from the camera side (+z)
  }
  return p;
}

FaceParams params_from_json(const nlohmann::json& j, const model::FaceModel& m, int64_t size) {
  if (!j.is_object()) throw InputError("params: the JSON must be an object (see docs/render.md)");
  static const char* known[] = {"pose", "beta", "alpha", "eta", "delta", "gamma"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find_if(std::begin(known), std::end(known), [&](const char* k) { return it.key() == k; }) ==
        std::end(known))
      throw InputError("params: unknown key '" + it.key() + "' (known: pose, beta, alpha, eta, delta, gamma)");
  FaceParams p = default_params(m, size);
  try {
    if (j.contains("pose")) {
      const auto& q = j["pose"];
      if (!q.is_object()) throw InputError("params: 'pose' must be an object {pitch, yaw, roll, scale, tx, ty}");
      static const char* pose_keys[] = {"pitch", "yaw", "roll", "scale", "tx", "ty"};
      for (auto it = q.begin(); it != q.end(); ++it)
        if (std::find_if(std::begin(pose_keys), std::end(pose_keys), [&](const char* k) { return it.key() == k; }) ==
            std::end(pose_keys))
          throw InputError("params: unknown key 'pose." + it.key() + "' (known: pitch, yaw, roll, scale, tx, ty)");
      p.pose = {float(number(q, "pitch", 0) * kDeg), float(number(q, "yaw", 0) * kDeg),
                float(number(q, "roll", 0) * kDeg),  number(q, "scale", p.pose[3]),
                number(q, "tx", p.pose[4]),          number(q, "ty", p.pose[5])};
    }
    if (j.contains("beta")) p.beta = floats(j["beta"], "beta", m.identity_modes());
    if (j.contains("alpha")) {
      if (j["alpha"].is_object()) {
        for (auto it = j["alpha"].begin(); it != j["alpha"].end(); ++it) {
          const std::string& name = it.key();
          const bool digits = !name.empty() && name.size() <= 3 &&
                              std::all_of(name.begin(), name.end(), [](char c) { return c >= '0' && c <= '9'; });
          if (!digits) throw InputError("params: 'alpha' key '" + name + "' is not a FACS number such as \"12\"");
          const int k = m.au_index(std::stoi(name));
          if (k < 0) throw InputError("params: 'alpha' names AU" + it.key() + ", which the model does not have");
          p.alpha[k] = it.value().get<float>();
          if (!std::isfinite(p.alpha[k])) throw InputError("params: 'alpha' of AU" + it.key() + " is not finite");
        }
      } else {
        p.alpha = floats(j["alpha"], "alpha", m.au_count());
      }
    }
    if (j.contains("eta") && !(j["eta"].is_string() && j["eta"] == "template"))
      p.eta = floats(j["eta"], "eta", m.au_count() * m.expression_shapes());
    if (j.contains("delta")) p.delta = floats(j["delta"], "delta", m.albedo_modes());
    if (j.contains("gamma")) p.gamma = floats(j["gamma"], "gamma", 27);
  } catch (const nlohmann::json::exception& e) { throw InputError(std::string("params: ") + e.what()); }
  return p;
}

nlohmann::json params_to_json(const FaceParams& p, const model::FaceModel& m) {
  nlohmann::json alpha = nlohmann::json::object();
  for (int64_t k = 0; k < m.au_count(); ++k) alpha[std::to_string(m.au_ids[k])] = p.alpha[k];
  return {{"pose",
           {{"pitch", p.pose[0] / kDeg},
            {"yaw", p.pose[1] / kDeg},
            {"roll", p.pose[2] / kDeg},
            {"scale", p.pose[3]},
            {"tx", p.pose[4]},
            {"ty", p.pose[5]}}},
          {"beta", p.beta},
          {"alpha", alpha},
          {"eta", p.eta},
          {"delta", p.delta},
          {"gamma", p.gamma}};
}

FaceRenderer::FaceRenderer(vk::Context& ctx, const model::FaceModel& m, int64_t batch, ops::RasterOptions raster)
    : ctx_(ctx),
      model_(m),
      dm_(model::upload_model(ctx, m)),
      topo_(ops::make_vertex_triangles(ctx, m.triangles, m.vertices)),
      raster_(raster),
      center_(ops::model_center(m.mean, m.landmarks)),
      B_(batch) {
  const int64_t B = batch, V = dm_.V, H = raster.height, W = raster.width;
  if (batch < 1) throw InputError("FaceRenderer: the batch must hold at least one face");
  layout_ = coefficient_layout(ctx, m, B);
  flat_ = Tensor::empty(ctx, {layout_.size}, DType::f32, "coefficients");
  flat_.fill(0.0f);  // the padding between groups too
  const Coefficients c = Coefficients::views(flat_, layout_);
  pose = c.pose, beta = c.beta, eta = c.eta, alpha = c.alpha, delta = c.delta, gamma = c.gamma;
  S = Tensor::empty(ctx, {B, V, 3}, DType::f32, "S");
  X = Tensor::empty(ctx, {B, V, 3}, DType::f32, "X");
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
}

void FaceRenderer::record(vk::Recorder& rec, const Coefficients& c) {
  ops::assemble_forward(rec, dm_, c.beta, c.eta, c.alpha, S);
  ops::project_forward(rec, c.pose, S, center_, X);
  ops::normals_forward(rec, topo_, X, normals, ops::NormalFrame::CameraFromImage);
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
  for (uint32_t l : model_.landmarks) out.insert(out.end(), {x[3 * l], x[3 * l + 1]});
  return out;
}

}  // namespace auface::render
