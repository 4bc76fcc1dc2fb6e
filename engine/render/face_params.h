#pragma once
// One face's parameters as plain data (paper Sec. 3.2) and their JSON form, the synthetic-data
// format of `auface render`; the renderer (render/face_renderer.h) and the network's head
// (objective/head.h) both read them.
#include <nlohmann/json_fwd.hpp>
#include <vector>

#include "model/face_model.h"
#include "render/coefficients.h"

namespace auface::render {

// One image's parameters rho = [s, R, t, beta, alpha, eta, delta, gamma] (paper Sec. 3.2).
struct FaceParams {
  std::vector<float> pose;   // 6: pitch, yaw, roll (radians), s (pixels per model unit), tx, ty (pixels)
  std::vector<float> beta;   // N
  std::vector<float> alpha;  // K
  std::vector<float> eta;    // K x M
  std::vector<float> delta;  // A
  std::vector<float> gamma;  // 3 x 9 (kLightParams)
  // The camera (ops/project.h): kappa = 1 / focal length (pixels), principal point px, py;
  // empty or kappa = 0: weak perspective (Eq. 11). Not a coefficient: fitting holds it fixed.
  std::vector<float> camera;
};

// A camera in FaceParams' form: {} for weak perspective, else (1 / focal_px, px, py).
std::vector<float> pinhole(double focal_px, double px, double py);
bool is_weak_perspective(const FaceParams& p);

// Mean face, frontal, filling about 80 % of a size x size image, template eta, white light.
FaceParams default_params(const model::FaceModel& m, int64_t size);
// JSON schema (docs/render.md): every key optional, defaults from default_params():
//   {"pose": {"pitch": deg, "yaw": deg, "roll": deg, "scale": px per unit, "tx": px, "ty": px},
//    "beta": [N], "alpha": [K] or {"12": 0.8, ...} (by FACS number), "eta": "template" or [[M] x K],
//    "delta": [A], "gamma": [27] or [[9], [9], [9]],
//    "camera": {"model": "weak-perspective"} or {"model": "pinhole", "focal_px": f, "cx": px, "cy": py}}
//   (a camera with focal_px is a pinhole; cx, cy default to the image centre)
// Throws InputError naming the key on a wrong length, a NaN or an unknown AU.
FaceParams params_from_json(const nlohmann::json& j, const model::FaceModel& m, int64_t size);
nlohmann::json params_to_json(const FaceParams& p, const model::FaceModel& m);

}  // namespace auface::render
