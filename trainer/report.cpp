#include "trainer/report.h"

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

namespace auface::train {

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
          {"seconds", r.value("seconds", 0.0)}};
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

// The page: styles, the renderer for each section kind, and a self-check that records script
// errors and blank canvases in <body data-report-status> (tests/test_report.cpp reads it from
// headless Chromium).
const char* kPage = R"page(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>@TITLE@</title>
<style>
body{font:14px/1.4 system-ui,sans-serif;margin:24px;color:#222;max-width:1400px}
h1{font-size:22px}h2{font-size:18px;margin-top:36px;border-bottom:1px solid #ccc}
.path{color:#777;font-size:12px}.grid{display:flex;flex-wrap:wrap;gap:12px}
.card{border:1px solid #ddd;border-radius:6px;padding:8px;width:340px}
.card img{width:106px;margin:1px;image-rendering:auto}.chip{display:inline-block;padding:1px 5px;margin:2px;border-radius:4px;background:#eee;font-size:12px}
.on{background:#2a7;color:#fff}table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ddd;padding:2px 8px;text-align:right}
.chart{width:640px;height:320px;display:inline-block;margin:8px}.warn{color:#b50}
</style></head>
<body data-report-status="pending">
<h1>@TITLE@</h1><div class="path">@GENERATED@</div>
<div id="sections"></div>
<script>@CHARTJS@</script>
<script type="application/json" id="report-data">@DATA@</script>
<script>
"use strict";
const errors = [];
window.addEventListener("error", e => errors.push(String(e.message)));
try {
const D = JSON.parse(document.getElementById("report-data").textContent);
Chart.defaults.animation = false;
Chart.defaults.responsive = false;
const root = document.getElementById("sections");
let nCharts = 0;
function el(tag, attrs, parent, text) {
  const e = document.createElement(tag);
  for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
  if (text !== undefined) e.textContent = text;
  if (parent) parent.appendChild(e);
  return e;
}
function fmt(x, d) { return (typeof x === "number" && isFinite(x)) ? x.toFixed(d === undefined ? 3 : d) : String(x); }
const palette = ["#1f77b4","#ff7f0e","#2ca02c","#d62728","#9467bd","#8c564b","#e377c2","#7f7f7f","#bcbd22","#17becf"];
function chart(parent, type, labels, datasets, xTitle, yTitle, logY) {
  const c = el("canvas", {width: 640, height: 320, class: "chart", id: "chart" + (nCharts++)}, parent);
  datasets.forEach((d, i) => { d.borderColor = d.borderColor || palette[i % 10]; d.backgroundColor = d.backgroundColor || palette[i % 10];
                               if (type === "line") { d.pointRadius = 0; d.borderWidth = 1.5; } });
  new Chart(c, {type: type, data: {labels: labels, datasets: datasets},
    options: {scales: {x: {type: type === "line" ? "linear" : "category", title: {display: true, text: xTitle}},
                       y: {type: logY ? "logarithmic" : "linear", title: {display: true, text: yTitle}}},
              plugins: {legend: {position: "bottom"}}}});
  return c;
}
function xy(rows, key) { return rows.filter(r => typeof r[key] === "number").map(r => ({x: r.step, y: r[key]})); }
function table(parent, head, rows) {
  const t = el("table", {}, parent), h = el("tr", {}, t);
  head.forEach(x => el("th", {}, h, x));
  rows.forEach(r => { const tr = el("tr", {}, t); r.forEach(x => el("td", {}, tr, x)); });
}
function heatmap(parent, m) {
  const size = 360, c = el("canvas", {width: size, height: size + 30, id: "chart" + (nCharts++)}, el("div", {class: "card"}, parent));
  const g = c.getContext("2d"), p = m.points, n = p.length / 4;
  let lo = [1e30, 1e30], hi = [-1e30, -1e30];
  for (let i = 0; i < n; i++) for (let d = 0; d < 2; d++) { lo[d] = Math.min(lo[d], p[4*i+d]); hi[d] = Math.max(hi[d], p[4*i+d]); }
  const s = 0.92 * size / Math.max(hi[0] - lo[0], hi[1] - lo[1], 1e-9);
  const order = Array.from({length: n}, (_, i) => i).sort((a, b) => p[4*a+2] - p[4*b+2]);
  const colour = e => { const u = Math.min(Math.max(e / 4, 0), 1);
    return "rgb(" + Math.round(255*u) + "," + Math.round(255*(1 - Math.abs(2*u - 1))) + "," + Math.round(255*(1 - u)) + ")"; };
  g.fillStyle = "#fff"; g.fillRect(0, 0, size, size + 30);
  for (const i of order) { g.fillStyle = colour(p[4*i+3]);
    g.fillRect(0.04*size + (p[4*i] - lo[0]) * s - 1.5, size - (0.04*size + (p[4*i+1] - lo[1]) * s) - 1.5, 3, 3); }
  for (let x = 0; x < 200; x++) { g.fillStyle = colour(4 * x / 199); g.fillRect(80 + x, size + 8, 1, 10); }
  g.fillStyle = "#222"; g.font = "12px sans-serif"; g.fillText("0 mm", 46, size + 18); g.fillText(">= 4 mm", 286, size + 18);
  el("div", {}, c.parentNode, m.name);
}
const render = {
  fit(s, box) {
    el("div", {class: "path"}, box, s.path + ": " + s.face_count + " face(s), landmark RMSE " + fmt(s.landmark_rmse_px, 2) +
       " px, " + fmt(s.seconds, 1) + " s");
    if (s.loss_history.length) {
      const pts = s.loss_history.map((y, i) => ({x: i + 1, y: y}));
      const split = s.stages.length ? s.stages.map(t => t.name + " (" + t.solver + "): " + t.steps).join(", then ")
                                    : "landmark stage to step " + s.landmark_steps + ", then photometric";
      chart(box, "line", undefined, [{label: "loss (" + split + ")", data: pts}], "step", "loss", true);
    }
    const aus = s.faces.length ? s.faces[0].aus.map(a => "AU" + a.au) : [];
    if (aus.length) chart(box, "bar", aus, s.faces.slice(0, 8).map(f => ({label: "face " + f.index, data: f.aus.map(a => a.probability)})),
                          "AU", "probability (Eq. 7)");
    const grid = el("div", {class: "grid"}, box);
    for (const f of s.faces) {
      const card = el("div", {class: "card"}, grid);
      for (const k of ["photo", "overlay", "shape"]) if (f[k]) el("img", {src: f[k], alt: k + " " + f.index}, card);
      el("div", {}, card, "face " + f.index + ": " + f.image + " (landmark RMSE " + fmt(f.landmark_rmse_px, 2) + " px)");
      const chips = el("div", {}, card);
      for (const a of f.aus) el("span", {class: "chip" + (a.occurrence ? " on" : "")}, chips, "AU" + a.au + " " + fmt(a.intensity, 2));
      for (const w of f.warnings) el("div", {class: "warn"}, card, w);
    }
    for (const x of s.failures) el("div", {class: "warn"}, box, "failed: " + x.image + ": " + x.error);
  },
  train(s, box) {
    el("div", {class: "path"}, box, s.path + ": " + s.logged + " logged steps, " + s.validation.length + " validations");
    const skip = new Set(["step", "stage_step", "stage", "lr", "grad_norm", "images_per_s", "clipped", "skipped", "validation"]);
    const terms = [];
    for (const r of s.steps) for (const k in r) if (!skip.has(k) && typeof r[k] === "number" && !terms.includes(k)) terms.push(k);
    chart(box, "line", undefined, terms.map(k => ({label: k, data: xy(s.steps, k).filter(p => p.y > 0)})), "step", "loss term", true);
    chart(box, "line", undefined, [{label: "learning rate", data: xy(s.steps, "lr")}, {label: "gradient norm", data: xy(s.steps, "grad_norm")}],
          "step", "", true);
    chart(box, "line", undefined, [{label: "images / s", data: xy(s.steps, "images_per_s")}], "step", "images / s");
    if (s.validation.length) {
      const keys = ["landmark_rmse_px", "vertex_error_mm", "mean_face_vertex_error_mm", "aligned_vertex_error_mm",
                    "mean_face_aligned_vertex_error_mm", "photometric", "au_f1"];
      chart(box, "line", undefined, keys.filter(k => s.validation.some(v => typeof v[k] === "number" && v[k] >= 0))
            .map(k => ({label: k, data: xy(s.validation, k), pointRadius: 2})), "step", "validation");
    }
    const stages = [];
    for (const r of s.steps) { const l = stages[stages.length - 1];
      if (!l || l.stage !== r.stage) stages.push({stage: r.stage, first: r.step, last: r.step, loss: r.loss}); else { l.last = r.step; l.loss = r.loss; } }
    table(box, ["stage", "first logged step", "last", "loss at last"], stages.map(x => [x.stage, x.first, x.last, fmt(x.loss, 4)]));
    if (s.config) el("pre", {}, box, s.config);
  },
  geometry(s, box) {
    const o = s.overall;
    el("div", {}, box, s.protocol + " protocol" + (s.neutral ? " (neutral meshes)" : "") + ": " + o.images + " images, " + o.points +
       " points: median " + fmt(o.median_mm) + " mm, mean " + fmt(o.mean_mm) + " mm, std " + fmt(o.std_mm) + " mm");
    const c = s.cumulative, pts = c.percent.map((y, i) => ({x: i * c.step_mm, y: y}));
    chart(box, "line", undefined, [{label: "points within x mm", data: pts}], "error [mm]", "percentage");
    table(box, ["image", "points", "median mm", "mean mm", "std mm", "landmark RMSE mm", "scale"],
          s.images.map(i => [i.name, i.points, fmt(i.median_mm), fmt(i.mean_mm), fmt(i.std_mm), fmt(i.landmark_rmse_mm), fmt(i.scale, 4)]));
    for (const f of s.failed) el("div", {class: "warn"}, box, "failed: " + f.name + ": " + f.error);
    const grid = el("div", {class: "grid"}, box);
    for (const m of s.heatmaps) heatmap(grid, m);
  },
  aus(s, box) {
    el("div", {}, box, "mean F1 " + fmt(s.mean_f1, 4) + " over " + Object.keys(s.per_au).length + " AUs; " + s.matched_rows +
       " rows matched (" + s.match + "), " + s.unmatched_predictions + " predictions and " + s.unmatched_labels + " labels unmatched");
    const ids = Object.keys(s.per_au).sort((a, b) => a - b);
    chart(box, "bar", ids.map(a => "AU" + a), ["precision", "recall", "f1"].map(k => ({label: k, data: ids.map(a => s.per_au[a][k])})),
          "AU", "score");
    table(box, ["AU", "precision", "recall", "F1", "n"], ids.map(a => { const x = s.per_au[a]; return ["AU" + a, fmt(x.precision), fmt(x.recall), fmt(x.f1), x.n]; }));
    if (s.folds) table(box, ["fold", "mean F1", "rows"], s.folds.map(f => [f.fold, fmt(f.mean_f1, 4), f.matched_rows]));
  }
};
const titles = {fit: "Fit / reconstruction", train: "Training run", geometry: "Geometry evaluation", aus: "AU evaluation"};
for (const s of D.sections) {
  const box = el("section", {}, root);
  el("h2", {}, box, titles[s.kind]);
  render[s.kind](s, box);
}
} catch (e) { errors.push(String(e && e.stack || e)); }
function selfCheck() {
  const blank = [];
  const canvases = document.querySelectorAll("canvas");
  for (const c of canvases) {
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let ink = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i+3] > 0 && (d[i] < 250 || d[i+1] < 250 || d[i+2] < 250)) ink++;
    if (ink < 50) blank.push(c.id);
  }
  document.body.dataset.reportStatus = errors.length ? "error: " + errors.join(" | ") :
    blank.length ? "blank: " + blank.join(",") : "ok canvases=" + canvases.length;
}
window.addEventListener("load", () => setTimeout(selfCheck, 50));
</script>
<p class="path">Charts: Chart.js 4.4.1 (MIT), inlined.</p>
</body></html>
)page";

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
  std::string page = kPage;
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

}  // namespace auface::train
