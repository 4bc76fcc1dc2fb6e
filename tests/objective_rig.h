#pragma once
// A small objective for the tests of the objective and of the landmark solver: two faces of the
// test model at 40 x 40 whose targets are renders of other faces.
#include <cstdint>
#include <random>
#include <vector>

#include "model_fixtures.h"
#include "objective/objective.h"
#include "render/coefficients.h"
#include "render/face_params.h"
#include "render/face_renderer.h"
#include "vk/recorder.h"

namespace auface::test {

// Coefficients of B faces of the test model near the default: random identity, AUs, pose.
inline std::vector<render::FaceParams> random_faces(const model::FaceModel& m, int64_t B, int64_t size, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<render::FaceParams> out;
  for (int64_t b = 0; b < B; ++b) {
    render::FaceParams p = render::default_params(m, size);
    for (auto& x : p.beta) x = 1.2f * u(rng);
    for (auto& x : p.alpha) x = 0.4f + 0.3f * u(rng);
    for (auto& x : p.eta) x += 0.05f * u(rng);
    for (auto& x : p.delta) x = 0.4f * u(rng);
    p.pose[0] = 0.1f * u(rng), p.pose[1] = 0.3f * u(rng), p.pose[2] = 0.1f * u(rng);
    p.pose[4] += 2 * u(rng), p.pose[5] += 2 * u(rng);
    out.push_back(p);
  }
  return out;
}

// An objective over B = 2 faces at 40 x 40 whose targets (image, landmarks) are renders of
// other faces, with AU labels for L_au-label.
struct Rig {
  objective::Objective obj;
  Tensor grad;
  render::Coefficients g;
  // pinhole: both faces seen through pinholes of focal 60 and 90 px (strong perspective on 40 px).
  Rig(vk::Context& ctx, const model::FaceModel& m, bool pinhole = false) : obj(ctx, m, 2, raster()) {
    render::FaceRenderer target(ctx, m, 2, raster());
    auto faces_with_cameras = [&](uint32_t seed) {
      auto f = random_faces(m, 2, 40, seed);
      for (int64_t b = 0; b < 2 && pinhole; ++b) f[size_t(b)].camera = render::pinhole(60.0 + 30.0 * b, 19.0, 22.0);
      return f;
    };
    target.render(faces_with_cameras(5));
    std::vector<float> rgb, lm;
    for (int64_t b = 0; b < 2; ++b) {
      const auto img = target.image(b, {0.3f, 0.3f, 0.3f});
      rgb.insert(rgb.end(), img.pixels.begin(), img.pixels.end());
      const auto l = target.landmarks_2d(b);
      lm.insert(lm.end(), l.begin(), l.end());
    }
    obj.images().upload(rgb);
    obj.landmarks().upload(lm);
    std::vector<float> labels(size_t(2 * m.au_count()), 9.0f);
    labels[0] = 1, labels[1] = 0, labels[size_t(m.au_count()) + 2] = 1;
    obj.au_labels().upload(labels);
    // The params term's targets: the target renders' shape coefficients.
    const auto truth = faces_with_cameras(5);
    std::vector<float> tb, ta;
    for (const auto& f : truth) {
      tb.insert(tb.end(), f.beta.begin(), f.beta.end());
      ta.insert(ta.end(), f.alpha.begin(), f.alpha.end());
    }
    obj.target_beta().upload(tb);
    obj.target_alpha().upload(ta);
    const auto faces = faces_with_cameras(9);
    for (int64_t b = 0; b < 2; ++b) obj.renderer().set_params(b, faces[size_t(b)]);
    grad = Tensor::empty(ctx, {obj.layout().size}, DType::f32, "grad");
    grad.fill(0.0f);
    g = render::Coefficients::views(grad, obj.layout(), "d ");
  }
  static ops::RasterOptions raster() {
    ops::RasterOptions o;
    o.width = o.height = 40;
    return o;
  }
  std::vector<float> run(vk::Context& ctx, const objective::LossWeights& w) {
    vk::Recorder rec(ctx);
    rec.begin();
    obj.record(rec, obj.renderer().coefficients(), g, w);
    rec.end();
    rec.run();
    return grad.download<float>();
  }
};

inline objective::LossWeights all_terms() {
  objective::LossWeights w;
  w[objective::Term::Image] = 1.0f;
  w[objective::Term::Landmark] = 3e-2f;
  w[objective::Term::Deformation] = 1e-2f;
  w[objective::Term::Identity] = 0.1f;
  w[objective::Term::SparseBeta] = 1e-3f;
  w[objective::Term::SparseAlpha] = 1e-3f;
  w[objective::Term::SparseDelta] = 1e-3f;
  w[objective::Term::AuLabel] = 0.1f;
  w[objective::Term::AuCorr] = 0.1f;
  w[objective::Term::Temporal] = 0.1f;
  w[objective::Term::Params] = 0.1f;
  return w;
}

}  // namespace auface::test
