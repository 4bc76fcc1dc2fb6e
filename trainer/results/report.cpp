#include "results/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "error.h"
#include "eval/geometry.h"
#include "frontend/align.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "version.h"

extern const char* const kAufaceChartJs;  // assets/vendor/chart.js, embedded by the build
// The page (assets/report/page.html, embedded by the build): styles, the renderer for each
// section kind, and a self-check that records script errors and blank canvases in
// <body data-report-status> (tests/test_cli.cpp's CliReport tests read it from headless Chromium).
extern const char* const kAufaceReportPage;
namespace auface::results {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string base64(const std::vector<unsigned char>& b) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  s.reserve((b.size() + 2) / 3 * 4);
  for (size_t i = 0; i < b.size(); i += 3) {
    const uint32_t v = uint32_t(b[i]) << 16 | (i + 1 < b.size() ? uint32_t(b[i + 1]) << 8 : 0) |
                       (i + 2 < b.size() ? uint32_t(b[i + 2]) : 0);
    s += t[v >> 18 & 63];
    s += t[v >> 12 & 63];
    s += i + 1 < b.size() ? t[v >> 6 & 63] : '=';
    s += i + 2 < b.size() ? t[v & 63] : '=';
  }
  return s;
}

// The photo region a face's crop covers (report.json's photo_to_crop and size), as a box.
struct Box {
  int64_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};
Box face_box(const json& face) {
  Box b;
  if (!face.contains("crop")) return b;
  const json& c = face["crop"];
  const frontend::Similarity to_crop{c["photo_to_crop"][0], c["photo_to_crop"][1], c["photo_to_crop"][2],
                                     c["photo_to_crop"][3]};
  const frontend::Similarity back = to_crop.inverse();
  const double S = c.value("size", 0.0);
  double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
  for (double u : {0.0, S})
    for (double v : {0.0, S}) {
      const auto q = back.apply(u, v);
      for (int d = 0; d < 2; ++d) {
        lo[d] = std::min(lo[d], q[size_t(d)]);
        hi[d] = std::max(hi[d], q[size_t(d)]);
      }
    }
  return {int64_t(std::floor(lo[0])), int64_t(std::floor(lo[1])), int64_t(std::ceil(hi[0])), int64_t(std::ceil(hi[1]))};
}

// A picture (cut to `box` when it has an area) as a data URI, at most `side` pixels on its
// longer side; "" when unreadable.
std::string thumbnail(const fs::path& p, int64_t side, const Box& box = {}) {
  if (!io::is_file(p)) return "";
  try {
    io::Image img = io::read_image_rgb(p.string());
    const int64_t x0 = std::clamp<int64_t>(box.x0, 0, img.width), x1 = std::clamp<int64_t>(box.x1, 0, img.width),
                  y0 = std::clamp<int64_t>(box.y0, 0, img.height), y1 = std::clamp<int64_t>(box.y1, 0, img.height);
    if (x1 - x0 >= 8 && y1 - y0 >= 8) {
      io::Image cut{x1 - x0, y1 - y0, img.channels, {}};
      for (int64_t y = y0; y < y1; ++y)
        cut.pixels.insert(cut.pixels.end(), img.pixels.begin() + (y * img.width + x0) * img.channels,
                          img.pixels.begin() + (y * img.width + x1) * img.channels);
      img = std::move(cut);
    }
    img = io::downscale(img, side);
    return "data:image/jpeg;base64," + base64(io::encode_image(img, "jpg"));
  } catch (const Error&) { return ""; }
}

// j[key] when it is there, else `fallback` (named, not a temporary: GCC 12 misreads those).
json field(const json& j, const char* key, const json& fallback) { return j.contains(key) ? j.at(key) : fallback; }

json read_json(const fs::path& p) { return io::read_json_file(p.string(), "report input"); }

// A video's fit over time (its faces carry timestamps): per face its time, AU intensities and
// occurrences, head pose (params.json) and detection score; the frames that failed, with their
// times; and a strip of overlay thumbnails spread over the clip. Null for photos.
json timeline(const fs::path& dir, const json& r) {
  const json faces = field(r, "faces", json::array());
  const bool timed = std::any_of(faces.begin(), faces.end(),
                                 [](const json& f) { return f.contains("timestamp") && f["timestamp"].is_number(); });
  if (!timed) return nullptr;
  json params = io::is_file(dir / "params.json") ? read_json(dir / "params.json") : json::array();
  if (!params.is_array()) params = json::array({params});
  json ids = json::array(), rows = json::array();
  for (size_t i = 0; i < faces.size(); ++i) {
    const json& f = faces[i];
    if (!f.contains("timestamp") || !f["timestamp"].is_number()) continue;
    std::vector<std::pair<int, json>> aus;
    const json au_map = field(f, "aus", json::object());
    for (const auto& [name, a] : au_map.items()) aus.emplace_back(std::stoi(name.substr(2)), a);
    std::sort(aus.begin(), aus.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    if (ids.empty())
      for (const auto& a : aus) ids.push_back(a.first);
    json intensity = json::array(), occurrence = json::array();
    for (const auto& a : aus) {
      intensity.push_back(a.second.value("intensity", 0.0));
      occurrence.push_back(a.second.value("occurrence", 0));
    }
    json row = {{"t", f["timestamp"]}, {"r", intensity}, {"c", occurrence}};
    const json pose = i < params.size() ? field(params[i], "pose", json::object()) : json::object();
    for (const char* k : {"yaw", "pitch", "roll"})
      if (pose.contains(k) && pose[k].is_number()) row[k] = pose[k];
    const json det = field(f, "detection", json::object());
    if (det.contains("score") && det["score"].is_number()) row["score"] = det["score"];
    rows.push_back(std::move(row));
  }
  json failed = json::array();
  const json failures = field(r, "failures", json::array());
  for (const auto& x : failures)
    if (x.contains("timestamp") && x["timestamp"].is_number())
      failed.push_back({{"t", x["timestamp"]}, {"undecodable", x.value("undecodable", false)}});
  json strip = json::array();
  const size_t shown = std::min<size_t>(16, faces.size());
  for (size_t k = 0; k < shown; ++k) {
    const size_t i = shown > 1 ? k * (faces.size() - 1) / (shown - 1) : 0;
    const json& f = faces[i];
    strip.push_back(
        {{"t", f.value("timestamp", 0.0)},
         {"overlay", thumbnail(dir / ("overlay_" + std::to_string(f.value("index", 0)) + ".png"), 120, face_box(f))}});
  }
  return {{"aus", ids}, {"rows", rows}, {"failed", failed}, {"strip", strip}};
}

json fit_section(const fs::path& dir) {
  const json r = read_json(dir / "report.json");
  json faces = json::array();
  const json all_faces = field(r, "faces", json::array());
  for (const auto& f : all_faces) {
    const std::string n = std::to_string(f.value("index", 0));
    const Box box = face_box(f);
    json aus = json::array();
    const json au_map = field(f, "aus", json::object());
    for (const auto& [name, a] : au_map.items())
      aus.push_back({{"au", std::stoi(name.substr(2))},
                     {"occurrence", a.value("occurrence", 0)},
                     {"intensity", a.value("intensity", 0.0)},
                     {"probability", a.value("probability", 0.0)}});
    std::sort(aus.begin(), aus.end(), [](const json& a, const json& b) { return a["au"] < b["au"]; });
    faces.push_back({{"index", f.value("index", 0)},
                     {"image", f.value("image", "")},
                     {"landmark_rmse_px", f.value("landmark_rmse_px", -1.0)},
                     {"warnings", field(f, "warnings", json::array())},
                     {"aus", aus},
                     {"photo", thumbnail(f.value("image", ""), 200, box)},
                     {"overlay", thumbnail(dir / ("overlay_" + n + ".png"), 200, box)},
                     {"shape", thumbnail(dir / ("shape_" + n + ".png"), 200, box)}});
    if (faces.size() == 48) break;  // a readable page; the rest are in report.json
  }
  return {{"kind", "fit"},
          {"path", dir.string()},
          {"faces", faces},
          {"face_count", all_faces.size()},
          {"failures", field(r, "failures", json::array())},
          {"loss_history", field(r, "loss_history", json::array())},
          {"landmark_steps", r.value("landmark_steps", 0)},
          {"stages", field(r, "stages", json::array())},
          {"final_terms", field(r, "final_terms", json::object())},
          {"landmark_rmse_px", r.value("landmark_rmse_px", -1.0)},
          {"seconds", r.value("seconds", 0.0)},
          {"timeline", timeline(dir, r)}};
}

json train_section(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("cannot open '" + file.string() + "'");
  json steps = json::array(), validation = json::array();
  std::string line;
  int64_t lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json j;
    try {
      j = json::parse(line);
    } catch (const json::exception&) {
      throw InputError("'" + file.string() + "' line " + std::to_string(lineno) + " is not a JSON object");
    }
    (j.value("validation", false) ? validation : steps).push_back(j);
  }
  // At most ~2000 points per curve: every k-th logged step (always the last).
  const size_t k = std::max<size_t>(1, steps.size() / 2000 + 1);
  json kept = json::array();
  for (size_t i = 0; i < steps.size(); ++i)
    if (i % k == 0 || i + 1 == steps.size()) kept.push_back(steps[i]);
  std::string config;
  if (std::ifstream c(file.parent_path() / "config.yaml"); c) {
    std::stringstream ss;
    ss << c.rdbuf();
    config = ss.str().substr(0, 20000);
  }
  return {{"kind", "train"},        {"path", file.parent_path().string()},
          {"steps", kept},          {"validation", validation},
          {"logged", steps.size()}, {"config", config}};
}

json geometry_section(const fs::path& file) {
  json g = read_json(file);
  const fs::path aligned = file.parent_path() / "aligned";
  json maps = json::array();
  const json images = field(g, "images", json::array());
  for (const auto& img : images) {
    if (maps.size() == 8) break;
    const fs::path p = aligned / (eval::aligned_stem(img.value("name", std::string())) + "_errors.obj");
    if (!io::is_file(p)) continue;
    // The scan points with their errors (colour = error), moved into the prediction's frame
    // (frontal for auface's meshes), at most ~12k of them.
    eval::Similarity a;
    const json& al = img["alignment"];
    a.s = al["s"];
    for (int i = 0; i < 9; ++i) a.R[size_t(i)] = al["R"][size_t(i)];
    for (int i = 0; i < 3; ++i) a.t[size_t(i)] = al["t"][size_t(i)];
    std::ifstream in(p);
    std::vector<double> pts, err;
    std::string tag;
    double x, y, z, r, gr, b;
    while (in >> tag >> x >> y >> z >> r >> gr >> b) {
      const double q[3] = {x, y, z};
      const auto u = a.inverse(q);
      pts.insert(pts.end(), {u[0], u[1], u[2]});
      err.push_back(r);  // red channel = min(error / 4 mm, 1), as eval writes it
    }
    const size_t n = err.size(), stride = std::max<size_t>(1, n / 12000 + 1);
    json flat = json::array();
    for (size_t i = 0; i < n; i += stride)
      for (double v : {pts[i * 3], pts[i * 3 + 1], pts[i * 3 + 2], err[i] * 4.0})
        flat.push_back(std::round(v * 1e4) / 1e4);
    maps.push_back({{"name", img["name"]}, {"points", flat}});
  }
  for (auto& img : g["images"]) img.erase("alignment");
  g["kind"] = "geometry";
  g["path"] = file.parent_path().string();
  g["heatmaps"] = maps;
  return g;
}

json aus_section(const fs::path& file) {
  json a = read_json(file);
  a["kind"] = "aus";
  a["path"] = file.string();
  return a;
}

std::vector<json> sections_for(const std::string& input) {
  const fs::path p(input);
  std::vector<json> out;
  auto is_aus = [](const fs::path& f) {
    try {
      const json j = read_json(f);
      return j.is_object() && j.contains("per_au") && j.contains("mean_f1");
    } catch (const InputError&) { return false; }
  };
  if (io::is_folder(p)) {
    if (io::is_file(p / "report.json")) out.push_back(fit_section(p));
    if (io::is_file(p / "metrics.jsonl")) out.push_back(train_section(p / "metrics.jsonl"));
    if (io::is_file(p / "geometry.json")) out.push_back(geometry_section(p / "geometry.json"));
    std::vector<fs::path> jsons;
    for (const auto& e : fs::directory_iterator(p))
      if (e.path().extension() == ".json" && e.path().filename() != "report.json" &&
          e.path().filename() != "geometry.json" && e.path().filename() != "params.json")
        jsons.push_back(e.path());
    std::sort(jsons.begin(), jsons.end());
    for (const auto& f : jsons)
      if (is_aus(f)) out.push_back(aus_section(f));
  } else if (io::is_file(p)) {
    if (p.filename() == "metrics.jsonl")
      out.push_back(train_section(p));
    else if (p.filename() == "report.json")
      out.push_back(fit_section(p.parent_path()));
    else if (p.filename() == "geometry.json")
      out.push_back(geometry_section(p));
    else if (is_aus(p))
      out.push_back(aus_section(p));
  } else {
    throw InputError("report: '" + input + "' does not exist");
  }
  if (out.empty())
    throw InputError("report: '" + input +
                     "' is no auface result (expected a folder or file with report.json, "
                     "metrics.jsonl, geometry.json or an `eval aus --json` file)");
  return out;
}

void replace_all(std::string& s, const std::string& key, const std::string& value) {
  const size_t at = s.find(key);
  if (at != std::string::npos) s.replace(at, key.size(), value);
}

std::string escape_html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

}  // namespace

std::string build_report(const std::vector<std::string>& inputs, const std::string& title) {
  if (inputs.empty()) throw InputError("report: no inputs");
  json sections = json::array();
  for (const auto& in : inputs)
    for (auto& s : sections_for(in)) sections.push_back(std::move(s));
  std::string data = json({{"sections", sections}}).dump();
  // Inside <script>, "</" would end the element early: JSON allows "<\/" for it.
  for (size_t at = 0; (at = data.find("</", at)) != std::string::npos; at += 3) data.replace(at, 2, "<\\/");
  std::string page = kAufaceReportPage;
  const std::string t = escape_html(title);
  replace_all(page, "@TITLE@", t);
  replace_all(page, "@TITLE@", t);
  replace_all(page, "@GENERATED@",
              escape_html("auface " + std::string(AUFACE_VERSION_STRING) + ": " + std::to_string(sections.size()) +
                          " section(s)"));
  // The library and the data last: they are long and contain '@'.
  replace_all(page, "@DATA@", data);
  const size_t at = page.find("@CHARTJS@");
  page.replace(at, 9, kAufaceChartJs);
  return page;
}

}  // namespace auface::results
