#include "render/face_params.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "error.h"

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

float number(const nlohmann::json& j, const std::string& key, float fallback, const std::string& group = "pose") {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number()) throw InputError("params: '" + group + "." + key + "' must be a number");
  const float v = j[key].get<float>();
  if (!std::isfinite(v)) throw InputError("params: '" + group + "." + key + "' is not finite");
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

std::vector<float> pinhole(double focal_px, double px, double py) {
  if (!(focal_px > 0) || !std::isfinite(focal_px) || !std::isfinite(px) || !std::isfinite(py))
    throw InputError("camera: the focal length must be a positive number of pixels and the principal point finite");
  return {float(1.0 / focal_px), float(px), float(py)};
}

bool is_weak_perspective(const FaceParams& p) { return p.camera.empty() || p.camera[0] == 0.0f; }

namespace {
std::vector<float> camera_from_json(const nlohmann::json& c, int64_t size) {
  if (!c.is_object()) throw InputError("params: 'camera' must be an object {model, focal_px, cx, cy}");
  static const char* keys[] = {"model", "focal_px", "cx", "cy"};
  for (auto it = c.begin(); it != c.end(); ++it)
    if (std::find_if(std::begin(keys), std::end(keys), [&](const char* k) { return it.key() == k; }) == std::end(keys))
      throw InputError("params: unknown key 'camera." + it.key() + "' (known: model, focal_px, cx, cy)");
  if (c.contains("model") && !c["model"].is_string()) throw InputError("params: 'camera.model' must be a string");
  const std::string model = c.value("model", c.contains("focal_px") ? "pinhole" : "weak-perspective");
  if (model == "weak-perspective") {
    if (c.contains("focal_px")) throw InputError("params: a weak-perspective 'camera' takes no 'focal_px'");
    return {};
  }
  if (model != "pinhole")
    throw InputError("params: 'camera.model' is '" + model + "' (known: weak-perspective, pinhole)");
  if (!c.contains("focal_px")) throw InputError("params: a pinhole 'camera' needs 'focal_px'");
  const float f = number(c, "focal_px", 0, "camera");
  if (!(f > 0)) throw InputError("params: 'camera.focal_px' must be positive");
  return pinhole(f, number(c, "cx", 0.5f * float(size), "camera"), number(c, "cy", 0.5f * float(size), "camera"));
}
}  // namespace

FaceParams params_from_json(const nlohmann::json& j, const model::FaceModel& m, int64_t size) {
  if (!j.is_object()) throw InputError("params: the JSON must be an object (see docs/render.md)");
  static const char* known[] = {"pose", "beta", "alpha", "eta", "delta", "gamma", "camera"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find_if(std::begin(known), std::end(known), [&](const char* k) { return it.key() == k; }) ==
        std::end(known))
      throw InputError("params: unknown key '" + it.key() + "' (known: pose, beta, alpha, eta, delta, gamma, camera)");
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
    if (j.contains("gamma")) p.gamma = floats(j["gamma"], "gamma", kLightParams);
    if (j.contains("camera")) p.camera = camera_from_json(j["camera"], size);
  } catch (const nlohmann::json::exception& e) { throw InputError(std::string("params: ") + e.what()); }
  return p;
}

nlohmann::json params_to_json(const FaceParams& p, const model::FaceModel& m) {
  nlohmann::json alpha = nlohmann::json::object();
  for (int64_t k = 0; k < m.au_count(); ++k) alpha[std::to_string(m.au_ids[k])] = p.alpha[k];
  nlohmann::json camera = {{"model", "weak-perspective"}};
  if (!is_weak_perspective(p))
    camera = {{"model", "pinhole"}, {"focal_px", 1.0 / double(p.camera[0])}, {"cx", p.camera[1]}, {"cy", p.camera[2]}};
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
          {"gamma", p.gamma},
          {"camera", camera}};
}

}  // namespace auface::render
