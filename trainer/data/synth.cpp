#include "data/synth.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "data/dataset.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/landmarks.h"
#include "render/face_renderer.h"

namespace fs = std::filesystem;

namespace auface::data {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

const std::vector<std::vector<int>>& prototypes() {
  static const std::vector<std::vector<int>> p = {{},           {6, 12},      {1, 2}, {4, 7, 24}, {1, 4, 15},
                                                  {10, 15, 17}, {1, 2, 4, 7}, {14},   {6, 12, 25}};
  return p;
}

// A smooth two-colour gradient at a random angle with per-pixel noise.
std::vector<float> background(int64_t size, std::mt19937& g) {
  std::uniform_real_distribution<float> u(0, 1);
  const float a[3] = {u(g), u(g), u(g)}, b[3] = {u(g), u(g), u(g)};
  const float ang = 6.2831853f * u(g), cx = std::cos(ang), cy = std::sin(ang);
  std::normal_distribution<float> n(0, 0.04f);
  std::vector<float> px(size_t(size * size * 3));
  for (int64_t y = 0; y < size; ++y)
    for (int64_t x = 0; x < size; ++x) {
      const float t =
          std::clamp(0.5f + ((float(x) / float(size) - 0.5f) * cx + (float(y) / float(size) - 0.5f) * cy), 0.0f, 1.0f);
      for (int c = 0; c < 3; ++c) px[size_t((y * size + x) * 3 + c)] = (1 - t) * a[c] + t * b[c] + n(g);
    }
  return px;
}

// One frame of a subject: a FACS prototype (and now and then one more AU) at random
// intensities, a random pose and light; the AUs it shows are appended to `active`.
render::FaceParams draw_frame(const render::FaceParams& base, const std::vector<float>& beta,
                              const std::vector<float>& delta, const model::FaceModel& m, const SynthOptions& o,
                              std::mt19937& g, std::uniform_real_distribution<float>& u,
                              std::vector<std::vector<int>>& active) {
  render::FaceParams p = base;
  p.beta = beta;
  p.delta = delta;
  std::vector<int> on = prototypes()[size_t(g() % prototypes().size())];
  if (u(g) < 0.3f) on.push_back(m.au_ids[size_t(g() % m.au_ids.size())]);
  std::vector<int> kept;
  for (int id : on) {
    const int k = m.au_index(id);
    if (k < 0 || p.alpha[size_t(k)] > 0) continue;
    p.alpha[size_t(k)] = 0.35f + 0.65f * u(g);
    kept.push_back(id);
  }
  active.push_back(kept);
  p.pose[0] = float((30 * u(g) - 15) * kDeg);
  p.pose[1] = float((2 * u(g) - 1) * o.max_yaw_deg * kDeg);
  p.pose[2] = float((20 * u(g) - 10) * kDeg);
  p.pose[3] *= 0.85f + 0.25f * u(g);
  p.pose[4] += 0.1f * float(o.size) * (u(g) - 0.5f);
  p.pose[5] += 0.1f * float(o.size) * (u(g) - 0.5f);
  const float ambient = 0.6f + 0.5f * u(g);
  const float dir3[3] = {0.5f * (u(g) - 0.5f), 0.5f * (u(g) - 0.5f), 0.3f * u(g)};
  for (int c = 0; c < 3; ++c) {
    const float tint = 0.9f + 0.2f * u(g);
    p.gamma[size_t(c * 9)] *= ambient * tint;
    for (int k = 1; k <= 3; ++k) p.gamma[size_t(c * 9 + k)] += dir3[k - 1] * p.gamma[size_t(c * 9)];
  }
  return p;
}

}  // namespace

SynthReport synthesize(vk::Context& ctx, const model::FaceModel& m, const std::string& dir, const SynthOptions& o) {
  if (o.subjects < 1 || o.frames < 1) throw InputError("synth: --subjects and --frames must be >= 1");
  if (o.size < 32 || o.size > 1024) throw InputError("synth: --size must be in [32, 1024]");
  if (!(o.unknown_share >= 0 && o.unknown_share <= 1) || !(o.val_share >= 0 && o.val_share < 1))
    throw InputError("synth: the unknown and validation shares must be in [0, 1)");
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path root(dir);
  io::make_folder(root / "images", "the synthetic set");
  io::make_folder(root / "params", "the synthetic set");
  std::mt19937 g(uint32_t(o.seed));
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> n(0, 1);
  ops::RasterOptions ro;
  ro.width = ro.height = o.size;
  render::FaceRenderer r(ctx, m, o.frames, ro);
  const int64_t val_subjects = int64_t(std::floor(o.val_share * double(o.subjects)));
  std::vector<Sample> rows;
  std::string csv = "image";
  for (int32_t id : m.au_ids) {
    char b[16];
    std::snprintf(b, sizeof b, ",AU%02d", id);
    csv += b;
  }
  csv += "\n";
  SynthReport rep;
  for (int64_t s = 0; s < o.subjects; ++s) {
    char subject[32];
    std::snprintf(subject, sizeof subject, "s%03lld", (long long)s);
    const render::FaceParams base = render::default_params(m, o.size);
    std::vector<float> beta(base.beta.size()), delta(base.delta.size());
    for (auto& x : beta) x = std::clamp(n(g), -2.5f, 2.5f);
    for (auto& x : delta) x = std::clamp(0.35f * n(g), -1.0f, 1.0f);
    std::vector<render::FaceParams> frames;
    std::vector<std::vector<int>> active;
    for (int64_t f = 0; f < o.frames; ++f) { frames.push_back(draw_frame(base, beta, delta, m, o, g, u, active)); }
    r.render(frames);
    for (int64_t f = 0; f < o.frames; ++f) {
      char stem[64];
      std::snprintf(stem, sizeof stem, "%s_f%02lld", subject, (long long)f);
      io::Image img = r.image(f);
      const auto cov = r.coverage(f);
      const auto bg = background(o.size, g);
      for (size_t i = 0; i < cov.size(); ++i)
        for (int c = 0; c < 3; ++c)
          if (cov[i] <= 0) img.pixels[3 * i + size_t(c)] = bg[3 * i + size_t(c)];
      // The draws are made for every image (the random stream does not depend on the shares).
      const double blur = u(g) < o.blur_share ? 0.3 + (o.max_blur_px - 0.3) * u(g) : 0.0;
      const float sigma = 0.005f + 0.015f * u(g);
      const bool jpeg = u(g) < o.jpeg_share;
      const int quality = o.jpeg_quality_min + int(std::lround((90 - o.jpeg_quality_min) * u(g)));
      if (blur > 0) img = io::gaussian_blur(img, blur);
      std::normal_distribution<float> noise(0, sigma);
      for (float& v : img.pixels) v = std::clamp(v + noise(g), 0.0f, 1.0f);
      const std::string ext = jpeg ? ".jpg" : ".png";
      Sample row;
      row.image = (root / "images" / (std::string(stem) + ext)).string();
      row.landmarks_file = (root / "images" / (std::string(stem) + ".pts")).string();
      row.params = (root / "params" / (std::string(stem) + ".json")).string();
      io::write_image(row.image, img, jpeg ? quality : 0);
      io::write_pts(row.landmarks_file, r.landmarks_2d(f));
      io::write_json(row.params, render::params_to_json(frames[size_t(f)], m));
      row.subject = row.sequence = subject;
      row.frame = f;
      row.split = s >= o.subjects - val_subjects ? "val" : "train";
      csv += "images/" + std::string(stem) + ext;
      for (int32_t id : m.au_ids) {
        const bool on = std::find(active[size_t(f)].begin(), active[size_t(f)].end(), id) != active[size_t(f)].end();
        const bool unknown = u(g) < o.unknown_share;
        if (!unknown) row.au[id] = on ? 1 : 0;
        csv += unknown ? ",9" : on ? ",1" : ",0";
      }
      csv += "\n";
      (row.split == "val" ? rep.val : rep.train) += 1;
      rows.push_back(std::move(row));
    }
  }
  io::write_atomically((root / "labels.csv").string(), [&](std::ostream& out) { out << csv; });
  rep.manifest = (root / "manifest.jsonl").string();
  write_manifest(rep.manifest, rows);
  rep.images = int64_t(rows.size());
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace auface::data
