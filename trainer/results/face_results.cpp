#include "results/face_results.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <future>
#include <utility>

#include "au/detect.h"
#include "fit/fitter.h"
#include "frontend/align.h"
#include "frontend/draw.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/landmarks.h"
#include "model/obj.h"
#include "ops/assemble.h"
#include "ops/shade.h"

namespace auface::results {

namespace fs = std::filesystem;

namespace {

// The model with a uniform grey albedo: the shape picture shows geometry, not texture.
model::FaceModel grey_model(const model::FaceModel& m) {
  model::FaceModel g = m;
  std::fill(g.albedo_mean.begin(), g.albedo_mean.end(), 0.72f);
  std::fill(g.albedo_basis.begin(), g.albedo_basis.end(), 0.0f);
  return g;
}

// A fixed light for the shape picture: ambient plus a key light from the camera's upper left.
std::vector<float> shape_light() {
  const float y0 = ops::neutral_sh()[0];
  std::vector<float> g(render::kLightParams, 0.0f);
  for (int c = 0; c < 3; ++c) {
    g[size_t(c * 9 + 0)] = 0.45f * y0;
    g[size_t(c * 9 + 1)] = 0.25f * y0;   // (1,-1): y, from above
    g[size_t(c * 9 + 2)] = 0.45f * y0;   // (1, 0): z, from the camera
    g[size_t(c * 9 + 3)] = -0.20f * y0;  // (1, 1): x, from the image left
  }
  return g;
}

// A crop-frame picture and its coverage, taken back to the photo's frame: only the box of the
// photo that the crop covers (x0, y0, the rgb's size); nothing of the render lies outside it.
struct Back {
  io::Image rgb;
  std::vector<float> alpha;
  int64_t x0 = 0, y0 = 0;
};

// The photo's pixels that a w x h picture mapped by `map` can reach (its corners' bounding box,
// a filter's reach wider), clipped to the photo: x0, y0, width, height (width 0: none).
std::array<int64_t, 4> reach(const frontend::Similarity& map, int64_t w, int64_t h, const io::Image& photo) {
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (const auto& [x, y] : {std::pair<double, double>{0, 0}, {double(w), 0}, {0, double(h)}, {double(w), double(h)}}) {
    const auto q = map.apply(x, y);
    for (int i = 0; i < 2; ++i) lo[i] = std::min(lo[i], q[size_t(i)]), hi[i] = std::max(hi[i], q[size_t(i)]);
  }
  const int64_t x0 = std::clamp<int64_t>(int64_t(std::floor(lo[0])) - 2, 0, photo.width),
                y0 = std::clamp<int64_t>(int64_t(std::floor(lo[1])) - 2, 0, photo.height),
                x1 = std::clamp<int64_t>(int64_t(std::ceil(hi[0])) + 2, 0, photo.width),
                y1 = std::clamp<int64_t>(int64_t(std::ceil(hi[1])) + 2, 0, photo.height);
  return {x0, y0, std::max<int64_t>(0, x1 - x0), std::max<int64_t>(0, y1 - y0)};
}

// `src` warped by `map` into the photo's box `box` (reach()).
io::Image warp_into(const io::Image& src, frontend::Similarity map, const std::array<int64_t, 4>& box,
                    const char* filter) {
  map.tx -= double(box[0]);
  map.ty -= double(box[1]);
  return frontend::warp(src, map, box[2], box[3], filter);
}

// `k`: the picture was rendered k times larger than the crop (same framing).
Back to_photo(const io::Image& crop_rgb, const std::vector<float>& crop_cov, const frontend::PreparedFace& f,
              const io::Image& photo, double k = 1) {
  Back b;
  frontend::Similarity map = f.to_photo;
  map.a /= k;
  map.b /= k;
  const auto box = reach(map, crop_rgb.width, crop_rgb.height, photo);
  if (box[2] == 0 || box[3] == 0) return b;
  b.x0 = box[0], b.y0 = box[1];
  b.rgb = warp_into(crop_rgb, map, box, "triangle");
  const io::Image cov{crop_rgb.width, crop_rgb.height, 1, crop_cov};
  b.alpha = warp_into(cov, map, box, "triangle").pixels;
  // The render's colours are premultiplied by its coverage after the filter: undo that at
  // the soft silhouette so edges do not darken.
  for (size_t i = 0; i < b.alpha.size(); ++i)
    if (b.alpha[i] > 1e-3f)
      for (int c = 0; c < 3; ++c) b.rgb.pixels[3 * i + c] = std::min(1.0f, b.rgb.pixels[3 * i + c] / b.alpha[i]);
  return b;
}

// b blended over the photo-sized picture `img` at its box.
void blend_back(io::Image& img, const Back& b, float opacity) {
  if (b.alpha.empty()) return;
  frontend::blend(img, b.rgb, b.alpha, opacity, b.x0, b.y0);
}

std::vector<float> times(const std::vector<float>& a, const std::vector<float>& b) {
  std::vector<float> r(a.size());
  for (size_t i = 0; i < a.size(); ++i) r[i] = a[i] * b[i];
  return r;
}

// The overlay (the fitted face over the photo), the shape picture (the grey mesh over the dimmed
// photo) and the mask the photometric loss used, each warped back into the photo's frame.
void write_pictures(const fs::path& dir, const std::string& n, const io::Image& photo,
                    const frontend::PreparedFace& face, const std::vector<float>& cov, const io::Image& picture_rgb,
                    const std::vector<float>& picture_cov, const io::Image& shape_rgb,
                    const std::vector<float>& shape_cov, double zoom) {
  auto shape_done = std::async(std::launch::async, [&] {
    io::Image shape = photo;
    frontend::dim(shape, 0.35f);
    blend_back(shape, to_photo(shape_rgb, shape_cov, face, photo, zoom), 1.0f);
    io::write_image((dir / ("shape_" + n + ".png")).string(), shape);
  });
  auto mask_done = std::async(std::launch::async, [&] {
    // The mask the photometric loss used: skin mask times the render's coverage.
    const io::Image mask_crop{face.crop.width, face.crop.height, 1, times(face.mask, cov)};
    io::Image mask{photo.width, photo.height, 1, std::vector<float>(size_t(photo.width * photo.height), 0.0f)};
    const auto box = reach(face.to_photo, mask_crop.width, mask_crop.height, photo);
    if (box[2] > 0 && box[3] > 0) {
      const io::Image part = warp_into(mask_crop, face.to_photo, box, "triangle");
      for (int64_t y = 0; y < box[3]; ++y)
        std::copy_n(part.pixels.begin() + y * box[2], box[2],
                    mask.pixels.begin() + (box[1] + y) * photo.width + box[0]);
    }
    io::write_image((dir / ("mask_" + n + ".png")).string(), mask);
  });
  {
    io::Image overlay = photo;
    blend_back(overlay, to_photo(picture_rgb, picture_cov, face, photo, zoom), 0.5f);
    io::write_image((dir / ("overlay_" + n + ".png")).string(), overlay);
  }
  shape_done.get();
  mask_done.get();
}

}  // namespace

PreparedInputs scan_inputs(const std::vector<std::string>& inputs, const InputReading& reading, FaceFinder& finder,
                           size_t keep_pixels, const char* command) {
  const auto t0 = std::chrono::steady_clock::now();
  PreparedInputs out;
  size_t released = 0;  // photos [0, released) hold no pixels
  for_each_photo(inputs, reading, [&](PhotoFaces&& p) {
    finder.find(p);
    out.photos.push_back(std::move(p));
    if (out.photos.size() > keep_pixels) {
      for (; released < out.photos.size(); ++released) release_pixels(out.photos[released]);
      out.streamed = true;
    }
  });
  finder.check_count();
  for (size_t i = 0; i < out.photos.size(); ++i) {
    const PhotoFaces& p = out.photos[i];
    if (!p.error.empty()) {
      out.failed.push_back(i);
      std::fprintf(stderr, "auface: error: %s\n", p.error.c_str());
      continue;
    }
    for (size_t f : p.selected) out.jobs.push_back(Job{i, int(f), p.from_file ? nullptr : &p.faces[f], {}});
    out.several_in_one |= p.selected.size() > 1;
  }
  if (out.jobs.empty())
    throw InputError(out.photos.size() == 1 ? out.photos[0].error
                                            : std::string(command) + ": no image had a usable face");
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::vector<size_t> prepare_jobs(PreparedInputs& in, const std::vector<size_t>& which, const InputReading& reading,
                                 const frontend::PrepareOptions& prep, const char* command) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<size_t> images;
  for (size_t j : which) images.push_back(in.jobs[j].image);
  reload_pixels(in.photos, images, reading, in.video);
  const io::Image& first = in.photos[in.jobs[0].image].photo;
  std::vector<size_t> ready;
  for (size_t j : which) {
    Job& job = in.jobs[j];
    PhotoFaces& p = in.photos[job.image];
    if (!p.error.empty()) continue;  // an earlier face of this photo failed
    try {
      if (!prep.align && (p.photo.width != first.width || p.photo.height != first.height))
        throw InputError(std::string(command) + " --no-align: '" + p.path + "' is " + std::to_string(p.photo.width) +
                         "x" + std::to_string(p.photo.height) +
                         ", unlike the first photo; drop --no-align to crop them");
      job.face = frontend::prepare_face(p.photo, p.faces[size_t(job.face_id)].landmarks, prep);
      ready.push_back(j);
    } catch (const InputError& e) {
      p.error = e.what();
      in.failed.push_back(job.image);
      std::fprintf(stderr, "auface: error: %s\n", p.error.c_str());
      while (!ready.empty() && in.jobs[ready.back()].image == job.image) ready.pop_back();
    }
  }
  in.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ready;
}

std::vector<std::vector<size_t>> photo_windows(const PreparedInputs& in, int64_t window) {
  std::vector<std::vector<size_t>> out;
  for (size_t j = 0; j < in.jobs.size();) {
    size_t e = j;
    while (e < in.jobs.size() && in.jobs[e].image == in.jobs[j].image) ++e;  // this photo's faces
    if (out.empty() || out.back().size() + (e - j) > size_t(window)) out.emplace_back();
    for (; j < e; ++j) out.back().push_back(j);
  }
  return out;
}

std::vector<size_t> next_window(PreparedInputs& in, std::vector<size_t>& loaded, const std::vector<size_t>& jobs,
                                const InputReading& reading, const frontend::PrepareOptions& prep,
                                const char* command) {
  for (size_t j : loaded) {
    in.jobs[j].face = {};
    if (in.streamed) release_pixels(in.photos[in.jobs[j].image]);
  }
  loaded = prepare_jobs(in, jobs, reading, prep, command);
  return loaded;
}

void check_camera_choice(const CameraChoice& c) {
  const std::string model = c.resolved();
  if (model != "weak" && model != "pinhole")
    throw InputError("--camera '" + model + "' is not a camera model (pinhole, weak)");
  if (c.focal_35mm != 0 && !(c.focal_35mm > 0 && std::isfinite(c.focal_35mm)))
    throw InputError("--focal-mm must be a positive focal length in millimetres (35 mm equivalent)");
  if (model == "weak" && c.focal_35mm > 0)
    throw InputError("--focal-mm gives a pinhole camera's focal length: drop it or --camera weak");
}

JobCameras job_cameras(const PreparedInputs& in, const std::vector<size_t>& which, const CameraChoice& c,
                       const model::FaceModel& m) {
  check_camera_choice(c);
  const std::string model = c.resolved();
  JobCameras out;
  for (size_t ji : which) {
    const Job& j = in.jobs[ji];
    const io::Image& photo = in.photos[j.image].photo;
    if (model == "weak") {
      out.cameras.emplace_back();
      out.source.push_back("weak");
      continue;
    }
    const double known = c.focal_35mm > 0 ? c.focal_35mm : photo.focal_35mm;
    out.source.push_back(c.focal_35mm > 0 ? "option" : known > 0 ? "exif" : "distance");
    if (known > 0) {
      const double f = ops::focal_px_from_35mm(known, std::hypot(double(photo.width), double(photo.height)));
      out.cameras.push_back(frontend::camera_through(
          render::pinhole(f, 0.5 * double(photo.width), 0.5 * double(photo.height)), j.face.to_crop));
    } else {
      // f = s d in the crop: s the starting scale (pixels per model unit), d the distance in
      // model units; the face on the optical axis (the crop's centre).
      const double s = fit::initial_pose(m, ops::model_center(m.mean, m.landmarks), j.face.landmarks)[3];
      const double half = 0.5 * double(j.face.crop.width);
      out.cameras.push_back(render::pinhole(std::max(1.0, s * kStartDistanceMm / model::mm_per_unit(m)), half, half));
    }
  }
  return out;
}

ResultsWriter::ResultsWriter(vk::Context& ctx, const model::FaceModel& m, fs::path dir, const ops::AuProbability& f)
    : ctx_(ctx),
      m_(m),
      dir_(std::move(dir)),
      f_(f),
      grey_(grey_model(m)),
      grey_albedo_(Tensor::from<float>(ctx, grey_.albedo_mean, {grey_.vertices, 3}, "grey albedo")) {
  fs::create_directories(dir_);
}

void ResultsWriter::add(const PreparedInputs& in, const std::vector<size_t>& which,
                        const std::vector<render::FaceParams>& estimates, render::FaceRenderer& rr) {
  const model::FaceModel& m = m_;
  std::vector<const Job*> jobs;
  for (size_t j : which) jobs.push_back(&in.jobs[j]);
  if (jobs.empty()) return;
  // 3. The pictures, rendered at the photo's own resolution of the face where that is finer
  // than the crop (a 64 px network crop would look blocky blown up onto the photo): k times
  // the crop, up to 512 px and 16 M pixels for the batch. The overlay: the fitted face; the
  // shape picture: the fitted mesh in grey under a fixed light, same poses.
  const int64_t S = jobs[0]->face.crop.width;
  double finest = 1;
  for (const Job* j : jobs) finest = std::max(finest, 1.0 / std::max(1e-6, j->face.to_crop.scale()));
  const double cap = std::sqrt(16.0e6 / double(jobs.size()));
  const int64_t P = std::max<int64_t>(S, std::min<int64_t>({int64_t(std::lround(S * finest)), 512, int64_t(cap)}));
  const double zoom = double(P) / double(S);
  ops::RasterOptions ro;
  ro.width = ro.height = P;
  // Both share the fit's model on the device; the shape picture's has a grey albedo (its
  // delta is zero, so the mean albedo is all it reads).
  model::DeviceModel grey_dm = model::share_device_model(rr.device_model());
  grey_dm.albedo_mean = grey_albedo_;
  render::FaceRenderer shaper(ctx_, grey_, std::move(grey_dm), int64_t(jobs.size()), ro),
      picture(ctx_, m, model::share_device_model(rr.device_model()), int64_t(jobs.size()), ro);
  std::vector<render::FaceParams> shape_params, picture_params;
  for (const auto& p : estimates) {
    render::FaceParams q = p;
    for (int i = 3; i < 6; ++i) q.pose[size_t(i)] *= float(zoom);  // scale, tx, ty in pixels
    q.camera = frontend::camera_through(q.camera, frontend::Similarity{zoom, 0, 0, 0});
    picture_params.push_back(q);
    std::fill(q.delta.begin(), q.delta.end(), 0.0f);
    q.gamma = shape_light();
    shape_params.push_back(q);
  }
  shaper.render(shape_params);
  picture.render(picture_params);

  // 4. Everything is computed; now the outputs, each written whole.
  for (size_t b = 0; b < jobs.size(); ++b) write_face(in, *jobs[b], b, estimates[b], rr, picture, shaper, zoom);
}

// One face's files and its entries in aus.csv, params.json and report.json's faces.
void ResultsWriter::write_face(const PreparedInputs& in, const Job& j, size_t b, const render::FaceParams& estimate,
                               render::FaceRenderer& rr, render::FaceRenderer& picture, render::FaceRenderer& shaper,
                               double zoom) {
  const model::FaceModel& m = m_;
  const auto& photos = in.photos;
  const fs::path& dir = dir_;
  const size_t index = faces_.size();
  const io::Image& photo = photos[j.image].photo;
  const std::string n = std::to_string(index);
  render::FaceParams p = estimate;
  p.pose = frontend::pose_to_photo(p.pose, j.face.to_photo);
  p.camera = frontend::camera_through(p.camera, j.face.to_photo);
  params_.push_back(render::params_to_json(p, m).dump());
  model::write_obj((dir / ("mesh_" + n + ".obj")).string(), rr.shape(int64_t(b)), m.triangles);
  // The identity alone (alpha = 0): what NoW scores (`auface eval geometry --neutral`).
  const auto& e = estimate;
  const std::vector<double> neutral = ops::ref::assemble_forward(
      m, 1, std::vector<double>(e.beta.begin(), e.beta.end()), std::vector<double>(e.eta.begin(), e.eta.end()),
      std::vector<double>(e.alpha.size(), 0.0));
  model::write_obj((dir / ("neutral_" + n + ".obj")).string(), std::vector<float>(neutral.begin(), neutral.end()),
                   m.triangles);

  // The three pictures (each a warp to the photo's frame and a PNG: about 0.1 s for a 512 px
  // photo) are made side by side from what the device gave back.
  write_pictures(dir, n, photo, j.face, rr.coverage(int64_t(b)), picture.image(int64_t(b)),
                 picture.coverage(int64_t(b)), shaper.image(int64_t(b)), shaper.coverage(int64_t(b)), zoom);

  const auto fitted = j.face.to_photo.map(rr.landmarks_2d(int64_t(b)));
  io::write_pts((dir / ("landmarks_" + n + ".pts")).string(), fitted);
  const auto& target = photos[j.image].faces[size_t(j.face_id)].landmarks;
  double se = 0;
  for (size_t k = 0; k < fitted.size(); ++k) se += double(fitted[k] - target[k]) * (fitted[k] - target[k]);
  se_photo_ += se;

  const PhotoFaces& source = photos[j.image];
  au_rows_.push_back({j.image, {source.path, j.face_id, source.frame, source.timestamp}});
  au_alpha_.push_back(estimate.alpha);
  nlohmann::json face = {
      {"index", index},
      {"image", photos[j.image].path},
      {"face_id", j.face_id},
      {"timestamp", source.timestamp >= 0 ? nlohmann::json(source.timestamp) : nlohmann::json()},
      {"landmarks", j.detection ? "detected" : "file"},
      {"eye_distance_px", j.face.eye_distance_px},
      {"landmark_rmse_px", std::sqrt(se / double(model::kLandmarks))},
      {"crop",
       {{"size", j.face.crop.width},
        {"photo_to_crop", {j.face.to_crop.a, j.face.to_crop.b, j.face.to_crop.tx, j.face.to_crop.ty}}}},
      {"warnings", j.face.warnings}};     // "aus" comes in finish, with the neutral
  if (!render::is_weak_perspective(p)) {  // the photo's camera, as params.json has it, and in 35 mm terms
    const double focal = 1.0 / double(p.camera[0]);
    face["camera"] = {
        {"model", "pinhole"},
        {"focal_px", focal},
        {"focal_35mm", ops::focal_35mm_from_px(focal, std::hypot(double(photo.width), double(photo.height)))},
        {"principal_point", {p.camera[1], p.camera[2]}}};
  } else {
    face["camera"] = {{"model", "weak-perspective"}};
  }
  if (j.detection)
    face["detection"] = {{"box", {j.detection->x0, j.detection->y0, j.detection->x1, j.detection->y1}},
                         {"score", j.detection->score}};
  faces_.push_back(face);
  for (const auto& w : j.face.warnings)
    std::fprintf(stderr, "auface: warning: %s: %s\n", photos[j.image].path.c_str(), w.c_str());
}

// The person's neutral of NeutralOptions (empty when none applies) and report.json's account of it.
static std::pair<std::vector<double>, nlohmann::json> choose_neutral(const std::vector<std::vector<float>>& alphas,
                                                                     bool one_person, const NeutralOptions& o,
                                                                     const std::vector<int32_t>& au_ids) {
  nlohmann::json j = {{"quantile", o.quantile}, {"min_faces", o.min_faces}, {"faces", alphas.size()}};
  const char* none = !o.enabled                    ? "off (--no-neutral)"
                     : !one_person                 ? "the faces are not of one person"
                     : alphas.size() < o.min_faces ? "too few faces of the person"
                                                   : nullptr;
  if (none) {
    j["applied"] = false;
    j["reason"] = none;
    return {{}, j};
  }
  std::vector<double> neutral = au::person_neutral(alphas, o.quantile);
  j["applied"] = true;
  nlohmann::json values = nlohmann::json::object();
  for (size_t k = 0; k < au_ids.size(); ++k) values["AU" + std::to_string(au_ids[k])] = neutral[k];
  j["alpha"] = values;
  return {std::move(neutral), j};
}

nlohmann::json ResultsWriter::state(size_t first, size_t count) const {
  nlohmann::json rows = nlohmann::json::array(), alpha = nlohmann::json::array(), params = nlohmann::json::array(),
                 faces = nlohmann::json::array();
  for (size_t i = first; i < std::min(first + count, au_rows_.size()); ++i) {
    const AuRow& r = au_rows_[i];
    rows.push_back({r.image, r.key.name, r.key.face_id, r.key.frame, r.key.timestamp});
    alpha.push_back(au_alpha_[i]);
    params.push_back(params_[i]);
    faces.push_back(faces_[i]);
  }
  return {{"rows", rows}, {"alpha", alpha}, {"params", params}, {"faces", faces}};
}

void ResultsWriter::restore(const nlohmann::json& j) {
  try {
    std::vector<AuRow> rows;
    for (const auto& r : j.at("rows"))
      rows.push_back({r.at(0).get<size_t>(),
                      {r.at(1).get<std::string>(), r.at(2).get<int>(), r.at(3).get<int>(), r.at(4).get<double>()}});
    const auto alpha = j.at("alpha").get<std::vector<std::vector<float>>>();
    const auto params = j.at("params").get<std::vector<std::string>>();
    const nlohmann::json& faces = j.at("faces");
    if (alpha.size() != rows.size() || params.size() != rows.size() || !faces.is_array() || faces.size() != rows.size())
      throw InputError("the results' state has lists of different lengths");
    au_rows_.insert(au_rows_.end(), rows.begin(), rows.end());
    au_alpha_.insert(au_alpha_.end(), alpha.begin(), alpha.end());
    params_.insert(params_.end(), params.begin(), params.end());
    for (const auto& f : faces) faces_.push_back(f);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("the results' state is not readable: ") + e.what());
  }
}

std::string WrittenResults::undecodable_note() const {
  if (undecodable_frames == 0) return "";
  return "; " + std::to_string(undecodable_frames) + " video frame(s) did not decode (rows with success 0)";
}

WrittenResults ResultsWriter::finish(const PreparedInputs& in, const render::FaceParams* subject, bool eta_fitted,
                                     const NeutralOptions& neutral_options) {
  const model::FaceModel& m = m_;
  const auto& photos = in.photos;
  nlohmann::json failures = nlohmann::json::array();
  auto [neutral, neutral_json] =
      choose_neutral(au_alpha_, subject != nullptr || neutral_options.one_person, neutral_options, m.au_ids);
  // aus.csv in photo order: a face's row, or a failed photo's (a video's rows in time).
  std::vector<std::pair<size_t, std::string>> rows;
  for (size_t i = 0; i < au_rows_.size(); ++i) {
    const au::Detection d = au::detect(au_alpha_[i], f_, neutral);
    rows.emplace_back(au_rows_[i].image, au::csv_row(au_rows_[i].key, &d, m.au_ids.size()));
    nlohmann::json aus = nlohmann::json::object();
    for (size_t k = 0; k < m.au_ids.size(); ++k)
      aus["AU" + std::to_string(m.au_ids[k])] = {{"intensity", d.intensity[k]},
                                                 {"occurrence", d.occurrence[k]},
                                                 {"probability", d.probability[k]},
                                                 {"raw", d.raw[k]}};
    faces_[i]["aus"] = aus;
  }
  std::vector<size_t> failed = in.failed;  // in photo order
  std::sort(failed.begin(), failed.end());
  size_t undecodable = 0;
  for (size_t i : failed) {
    const PhotoFaces& p = photos[i];
    undecodable += p.undecodable;
    rows.emplace_back(i, au::csv_row({p.path, 0, p.frame, p.timestamp}, nullptr, m.au_ids.size()));
    nlohmann::json f = {{"image", p.path}, {"error", p.error}};
    if (p.frame >= 0) {
      f["frame"] = p.frame;
      f["timestamp"] = p.timestamp;
      f["undecodable"] = p.undecodable;
    }
    failures.push_back(std::move(f));
  }
  std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::string csv = au::csv_header(m.au_ids);
  for (const auto& r : rows) csv += r.second;
  io::write_atomically((dir_ / "aus.csv").string(), [&](std::ostream& s) { s << csv; });
  io::write_atomically((dir_ / "params.json").string(), [&](std::ostream& s) {
    if (params_.size() == 1) {
      s << nlohmann::json::parse(params_[0]).dump(2) << "\n";
      return;
    }
    s << "[\n";
    for (size_t i = 0; i < params_.size(); ++i) s << "  " << params_[i] << (i + 1 < params_.size() ? ",\n" : "\n");
    s << "]\n";
  });
  if (subject) {
    // The subject's shared parameters: beta, and eta (fitted with --fit-eta, else the template).
    nlohmann::json eta = nlohmann::json::array();
    const size_t M = size_t(m.expression_shapes());
    for (size_t k = 0; k < m.au_ids.size(); ++k)
      eta.push_back(std::vector<float>(subject->eta.begin() + long(k * M), subject->eta.begin() + long((k + 1) * M)));
    io::write_json((dir_ / "identity.json").string(), {{"frames", faces_.size()},
                                                       {"beta", subject->beta},
                                                       {"eta", eta},
                                                       {"eta_fitted", eta_fitted},
                                                       {"au_ids", m.au_ids},
                                                       {"neutral", neutral_json}});
  }
  WrittenResults w;
  w.faces = faces_;
  w.failures = failures;
  w.neutral = neutral_json;
  w.undecodable_frames = undecodable;
  w.landmark_rmse_px = std::sqrt(se_photo_ / double(std::max<size_t>(1, faces_.size()) * model::kLandmarks));
  return w;
}

}  // namespace auface::results
