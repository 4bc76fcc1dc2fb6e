// auface eval geometry | aus: scoring as the field reports it (docs/evaluation.md).
//   geometry: NoW's or BU-3DFE's protocol on predicted meshes against ground-truth scans;
//   aus: per-AU precision / recall / F1 of predicted occurrences against labels.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "au/labels.h"
#include "cli.h"
#include "data/dataset.h"
#include "eval/geometry.h"
#include "io/atomic_file.h"
#include "io/csv.h"
#include "io/output_folder.h"
#include "model/face_model.h"
#include "model/obj.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

struct Pair {
  std::string name, prediction, scan, scan_landmarks, prediction_landmarks;
};

std::string resolve(const std::string& p, const fs::path& base) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (base / p).lexically_normal().string();
}

std::vector<Pair> read_pairs(const std::string& path) {
  const io::CsvTable t = io::read_csv(path, int64_t(64) << 20);
  for (const char* c : {"name", "prediction", "scan", "scan_landmarks"})
    if (t.column(c) < 0)
      throw InputError("'" + path + "' has no column '" + c +
                       "' (header: name,prediction,scan,scan_landmarks[,prediction_landmarks])");
  const fs::path base = fs::path(path).parent_path();
  const int pl = t.column("prediction_landmarks");
  std::vector<Pair> out;
  std::set<std::string> names;
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    Pair p{row[size_t(t.column("name"))], resolve(row[size_t(t.column("prediction"))], base),
           resolve(row[size_t(t.column("scan"))], base), resolve(row[size_t(t.column("scan_landmarks"))], base),
           pl >= 0 ? resolve(row[size_t(pl)], base) : ""};
    if (p.name.empty() || p.prediction.empty() || p.scan.empty())
      throw InputError(t.where(r) + ": name, prediction and scan must all be given");
    if (!names.insert(p.name).second) throw InputError(t.where(r) + ": the name '" + p.name + "' appears twice");
    out.push_back(p);
  }
  if (out.empty()) throw InputError("'" + path + "' lists no pairs");
  return out;
}

// The scan points coloured by error (blue 0 mm .. red >= 4 mm) as OBJ vertex colours.
void write_error_points(const std::string& path, const std::vector<double>& pts, const std::vector<double>& d) {
  io::write_atomically(path, [&](std::ostream& s) {
    char buf[160];
    for (size_t i = 0; i < d.size(); ++i) {
      const double u = std::clamp(d[i] / 4.0, 0.0, 1.0);
      std::snprintf(buf, sizeof buf, "v %.6f %.6f %.6f %.3f %.3f %.3f\n", pts[i * 3], pts[i * 3 + 1], pts[i * 3 + 2], u,
                    1 - std::abs(2 * u - 1), 1 - u);
      s << buf;
    }
  });
}

struct GeometryCommand {
  std::string pairs, out, model, protocol = "now", unit = "mm";
  Pair one;
  bool neutral = false, save_aligned = false, overwrite = false;
  int face = 0;
  double icp_distance = 10;
};

// What the pairs scored so far add up to: geometry.json's rows, the failures, every distance.
struct GeometryScores {
  nlohmann::json images = nlohmann::json::array(), failed = nlohmann::json::array();
  std::vector<double> all;
  std::string csv = "name,points,median_mm,mean_mm,std_mm,landmark_rmse_mm,scale,iterations\n";
};

// The pairs to score: the PAIRS table, or the one pair of --prediction / --scan.
std::vector<Pair> geometry_pairs(GeometryCommand& o) {
  std::vector<Pair> pairs;
  if (!o.pairs.empty()) {
    if (!o.one.prediction.empty() || !o.one.scan.empty())
      throw InputError("give either a PAIRS table or --prediction/--scan/--scan-landmarks, not both");
    pairs = read_pairs(o.pairs);
  } else {
    if (o.one.prediction.empty() || o.one.scan.empty())
      throw InputError("eval geometry: give a PAIRS table, or --prediction and --scan (with --scan-landmarks)");
    if (o.one.name.empty()) o.one.name = fs::path(o.one.prediction).filename().string();
    pairs.push_back(o.one);
  }
  return pairs;
}

// Scores one pair into `scores` (and its aligned meshes into dir/aligned with --save-aligned).
void score_pair(const GeometryCommand& o, const Pair& p, const model::FaceModel& m, const std::vector<uint32_t>& now7,
                const eval::ScoreOptions& so, const fs::path& dir, GeometryScores& scores) {
  std::string pred = p.prediction;
  if (io::is_folder(pred))
    pred = (fs::path(pred) / ((o.neutral ? "neutral_" : "mesh_") + std::to_string(o.face) + ".obj")).string();
  const eval::Mesh pm = eval::read_mesh(pred), sm = eval::read_mesh(p.scan);
  // A mesh's 7 landmarks: its landmark file, else the model's vertices for its topology.
  auto landmarks = [&](const eval::Mesh& mesh, const std::string& file, const std::string& mesh_path,
                       const char* column) {
    if (!file.empty()) return eval::read_landmarks_3d(file, 7);
    if (!now7.empty() && mesh.vertex_count() == m.vertices)
      return eval::vertex_landmarks(mesh, now7, "'" + mesh_path + "'");
    throw InputError("'" + mesh_path + "': no landmarks (give " + column +
                     ", or --model for meshes in the model's topology, e.g. ground truth of synthetic data)");
  };
  const std::vector<double> pl = landmarks(pm, p.prediction_landmarks, pred, "prediction_landmarks"),
                            sl = landmarks(sm, p.scan_landmarks, p.scan, "scan_landmarks");
  const eval::ScoreResult r = eval::score(pm, pl, sm, sl, so);
  const eval::Summary s = eval::summarise(r.distances_mm);
  scores.all.insert(scores.all.end(), r.distances_mm.begin(), r.distances_mm.end());
  scores.images.push_back({{"name", p.name},
                           {"prediction", pred},
                           {"scan", p.scan},
                           {"points", s.n},
                           {"median_mm", s.median},
                           {"mean_mm", s.mean},
                           {"std_mm", s.std},
                           {"landmark_rmse_mm", r.landmark_rmse_mm},
                           {"scale", r.alignment.s},
                           {"iterations", r.iterations},
                           {"alignment", {{"s", r.alignment.s}, {"R", r.alignment.R}, {"t", r.alignment.t}}}});
  if (r.icp_fitness >= 0) scores.images.back()["icp_fitness"] = r.icp_fitness;
  char buf[256];
  std::snprintf(buf, sizeof buf, ",%lld,%.6f,%.6f,%.6f,%.6f,%.6g,%d\n", static_cast<long long>(s.n), s.median, s.mean,
                s.std, r.landmark_rmse_mm, r.alignment.s, r.iterations);
  scores.csv += io::csv_cell(p.name) + buf;
  if (o.save_aligned) {
    const std::string stem = (dir / "aligned" / eval::aligned_stem(p.name)).string();
    std::vector<float> v(r.aligned.begin(), r.aligned.end());
    model::write_obj(stem + ".obj", v, pm.f);
    write_error_points(stem + "_errors.obj", r.points, r.distances_mm);
  }
  std::printf("%-40s %7lld points  median %.3f  mean %.3f  std %.3f mm\n", p.name.c_str(), static_cast<long long>(s.n),
              s.median, s.mean, s.std);
}

int run_eval_geometry(GeometryCommand& o) {
  const std::vector<Pair> pairs = geometry_pairs(o);
  model::FaceModel m;
  std::vector<uint32_t> now7;
  if (!o.model.empty()) {
    m = model::load_model(o.model);
    for (int i : model::kNow7) now7.push_back(m.landmarks[size_t(i)]);
  }
  eval::ScoreOptions so;
  so.protocol = o.protocol == "now" ? eval::Protocol::Now : eval::Protocol::Bu3dfe;
  so.unit_to_mm = o.unit == "mm" ? 1.0 : (o.unit == "cm" ? 10.0 : 1000.0);
  so.icp_max_distance_mm = o.icp_distance;
  std::vector<std::string> inputs{o.pairs, o.model};
  for (const Pair& p : pairs)
    inputs.insert(inputs.end(), {p.prediction, p.scan, p.scan_landmarks, p.prediction_landmarks});
  io::OutputFolder out(o.out, o.overwrite, inputs, "eval geometry");
  const fs::path dir = out.path();
  if (o.save_aligned) fs::create_directories(dir / "aligned");

  GeometryScores scores;
  for (const Pair& p : pairs) {
    try {
      score_pair(o, p, m, now7, so, dir, scores);
    } catch (const InputError& e) {
      std::fprintf(stderr, "auface: eval geometry: %s: %s\n", p.name.c_str(), e.what());
      scores.failed.push_back({{"name", p.name}, {"error", e.what()}});
    }
  }
  nlohmann::json& images = scores.images;
  const std::vector<double>& all = scores.all;
  const nlohmann::json& failed = scores.failed;
  const std::string& csv = scores.csv;
  const eval::Summary s = eval::summarise(all);
  const double step = 0.05, max_mm = 10;
  nlohmann::json j = {
      {"protocol", eval::protocol_name(so.protocol)},
      {"scan_unit", o.unit},
      {"neutral", o.neutral},
      {"overall",
       {{"images", images.size()}, {"points", s.n}, {"median_mm", s.median}, {"mean_mm", s.mean}, {"std_mm", s.std}}},
      {"cumulative", {{"step_mm", step}, {"max_mm", max_mm}, {"percent", eval::cumulative_percent(all, max_mm, step)}}},
      {"images", images},
      {"failed", failed}};
  io::write_atomically((dir / "geometry.csv").string(), [&](std::ostream& f) { f << csv; });
  io::write_json((dir / "geometry.json").string(), j);
  out.commit();
  std::printf("%s: %zu of %zu scored, %lld points: median %.3f  mean %.3f  std %.3f mm -> %s\n",
              eval::protocol_name(so.protocol), images.size(), pairs.size(), static_cast<long long>(s.n), s.median,
              s.mean, s.std, (out.destination() / "geometry.json").c_str());
  return failed.empty() ? 0 : 2;
}

void register_geometry(CLI::App& eval, Action& action) {
  auto o = std::make_shared<GeometryCommand>();
  CLI::App* sub = eval.add_subcommand("geometry", "Score predicted meshes against scans (NoW or BU-3DFE protocol)");
  sub->add_option("PAIRS", o->pairs,
                  "CSV with columns name,prediction,scan,scan_landmarks[,prediction_landmarks]; paths relative to it; "
                  "empty landmark cells: from --model");
  sub->add_option("--prediction", o->one.prediction, "One predicted mesh (.obj/.ply) or auface result folder");
  sub->add_option("--scan", o->one.scan, "Its ground-truth scan (.obj, .ply, VRML97 .wrl)");
  sub->add_option("--scan-landmarks", o->one.scan_landmarks, "The scan's 7 landmarks (.pp or .txt, NoW's order)");
  sub->add_option("--prediction-landmarks", o->one.prediction_landmarks, "The prediction's 7 landmarks (.pp or .txt)");
  sub->add_option("--name", o->one.name, "Name of the one pair in the outputs (default: the prediction's name)");
  sub->add_option("--model", o->model,
                  "Face model: predictions in its topology take their 7 landmarks from its /landmarks/now7 vertices");
  sub->add_option("--protocol", o->protocol, "now (default) or bu3dfe")->check(CLI::IsMember({"now", "bu3dfe"}));
  sub->add_option("--scan-unit", o->unit, "Unit of the scans: mm (default), cm or m")
      ->check(CLI::IsMember({"mm", "cm", "m"}));
  sub->add_flag("--neutral", o->neutral, "Score identity-only meshes (NoW): neutral_N.obj of auface result folders");
  sub->add_option("--face", o->face, "Face index in auface result folders (default 0)")->check(non_negative());
  sub->add_option("--icp-distance", o->icp_distance, "BU-3DFE: ICP correspondence distance in mm (default 10)")
      ->check(positive());
  sub->add_flag("--save-aligned", o->save_aligned,
                "Also write aligned/NAME.obj (the aligned prediction) and aligned/NAME_errors.obj (scan points "
                "coloured by error)");
  sub->add_option("-o,--output", o->out, "Folder for geometry.json and geometry.csv")->required();
  sub->add_flag("--overwrite", o->overwrite,
                "Replace an existing output folder that holds files auface did not write (auface's own are replaced "
                "whole anyway)");
  sub->callback([o, &action] { action = [o] { return run_eval_geometry(*o); }; });
}

// The manifest's AU labels as a label table keyed by image path.
au::AuTable manifest_labels(const data::Manifest& m) {
  au::AuTable t;
  t.path = m.path;
  t.key_column = "image";
  t.kind = "label";
  std::set<int32_t> aus;
  for (const auto& s : m.rows)
    for (const auto& [au, v] : s.au) aus.insert(au);
  t.aus.assign(aus.begin(), aus.end());
  for (size_t r = 0; r < m.rows.size(); ++r) {
    t.keys.push_back(m.rows[r].image);
    t.lines.push_back(int64_t(r) + 1);
    for (int32_t au : t.aus) {
      const auto it = m.rows[r].au.find(au);
      t.values.push_back(it == m.rows[r].au.end() ? au::kNotCoded : it->second);
    }
  }
  if (t.aus.empty()) throw InputError("'" + m.path + "' has no AU labels (no row has an \"au\" entry)");
  return t;
}

nlohmann::json evaluation_json(const au::Evaluation& e) {
  nlohmann::json per = nlohmann::json::object();
  for (size_t k = 0; k < e.aus.size(); ++k) {
    const au::AuScore& s = e.scores[k];
    per[std::to_string(e.aus[k])] = {{"precision", s.precision()},
                                     {"recall", s.recall()},
                                     {"f1", s.f1()},
                                     {"n", s.tp + s.fp + s.fn + s.tn},
                                     {"tp", s.tp},
                                     {"fp", s.fp},
                                     {"fn", s.fn},
                                     {"tn", s.tn}};
  }
  return {{"mean_f1", e.mean_f1},
          {"per_au", per},
          {"match", au::match_name(e.match)},
          {"matched_rows", e.matched},
          {"unmatched_predictions", e.unmatched_predictions},
          {"unmatched_labels", e.unmatched_labels},
          {"rows_without_prediction", e.no_prediction}};
}

void print_evaluation(const au::Evaluation& e, const std::string& title) {
  std::printf("%s: %lld rows matched (%s keys), %lld predictions and %lld labels unmatched\n", title.c_str(),
              static_cast<long long>(e.matched), au::match_name(e.match),
              static_cast<long long>(e.unmatched_predictions), static_cast<long long>(e.unmatched_labels));
  std::printf("  AU    precision recall  F1      n\n");
  for (size_t k = 0; k < e.aus.size(); ++k) {
    const au::AuScore& s = e.scores[k];
    std::printf("  AU%-3d %.3f     %.3f   %.3f  %d\n", e.aus[k], s.precision(), s.recall(), s.f1(),
                s.tp + s.fp + s.fn + s.tn);
  }
  std::printf("  mean F1 %.4f over %zu AUs\n", e.mean_f1, e.aus.size());
}

struct AusCommand {
  std::string predictions, labels, manifest, json, pred_key, label_key, match = "auto";
  std::vector<int32_t> aus;
  double threshold = 0.5;
  bool folds = false;
};

int run_aus(const AusCommand& o) {
  if (o.labels.empty() == o.manifest.empty()) throw InputError("eval aus: give either a LABELS table or --manifest");
  if (o.folds && o.manifest.empty()) throw InputError("eval aus: --folds needs --manifest (folds come from its rows)");
  const au::AuTable pred = au::read_au_table(o.predictions, au::Role::Predictions, o.pred_key, o.threshold);
  data::Manifest man;
  const au::AuTable lab = o.manifest.empty() ? au::read_au_table(o.labels, au::Role::Labels, o.label_key)
                                             : manifest_labels(man = data::read_manifest(o.manifest));
  const au::Match match = au::match_from_name(o.match);
  const au::Evaluation all = au::evaluate(pred, lab, match, o.aus);
  if (all.matched == 0)
    throw InputError("eval aus: no prediction row pairs with a label row (prediction keys like '" +
                     (pred.keys.empty() ? std::string() : pred.keys[0]) + "' in column '" + pred.key_column +
                     "', label keys like '" + (lab.keys.empty() ? std::string() : lab.keys[0]) + "' in column '" +
                     lab.key_column +
                     "'): choose the key columns with --pred-key / --label-key or the rule with --match");
  print_evaluation(all, "all rows");
  nlohmann::json j = evaluation_json(all);
  j["predictions"] = o.predictions;
  j["labels"] = o.manifest.empty() ? o.labels : o.manifest;
  j["kind"] = pred.kind;
  if (pred.kind == "probability") j["threshold"] = o.threshold;
  if (o.folds) {
    std::map<int, std::vector<size_t>> folds;
    for (size_t r = 0; r < man.rows.size(); ++r)
      if (man.rows[r].fold >= 0) folds[man.rows[r].fold].push_back(r);
    if (folds.empty()) throw InputError("'" + o.manifest + "' assigns no row a fold (\"fold\": 0, 1, 2)");
    nlohmann::json fj = nlohmann::json::array();
    double sum = 0;
    std::map<int32_t, double> per_au;
    for (const auto& [f, rows] : folds) {
      const au::Evaluation e = au::evaluate(pred, lab, all.match, all.aus, rows);
      print_evaluation(e, "fold " + std::to_string(f));
      nlohmann::json x = evaluation_json(e);
      x["fold"] = f;
      fj.push_back(x);
      sum += e.mean_f1;
      for (size_t k = 0; k < e.aus.size(); ++k) per_au[e.aus[k]] += e.scores[k].f1() / double(folds.size());
    }
    j["folds"] = fj;
    j["mean_f1_over_folds"] = sum / double(folds.size());
    nlohmann::json pa = nlohmann::json::object();
    for (const auto& [au, f1] : per_au) pa[std::to_string(au)] = f1;
    j["per_au_f1_over_folds"] = pa;
    std::printf("mean F1 over %zu folds: %.4f\n", folds.size(), sum / double(folds.size()));
  }
  if (!o.json.empty()) io::write_json(o.json, j);
  return 0;
}

void register_aus(CLI::App& eval, Action& action) {
  auto o = std::make_shared<AusCommand>();
  CLI::App* sub = eval.add_subcommand("aus", "Per-AU precision, recall and F1 of predicted occurrences against labels");
  sub->add_option("PREDICTIONS", o->predictions, "aus.csv from fit / reconstruct, or an OpenFace-style CSV")
      ->required();
  sub->add_option("LABELS", o->labels, "Label CSV (AU1 / AU01 / 1 / AU01_c columns; 0, 1, 9 or empty)");
  sub->add_option("--manifest", o->manifest, "Take the labels (and with --folds the folds) from a training manifest");
  sub->add_flag("--folds", o->folds, "Score each fold of the manifest separately and report the mean over folds");
  sub->add_option("--aus", o->aus, "Only these AUs (FACS numbers; default: every AU both tables have)")->delimiter(',');
  sub->add_option("--threshold", o->threshold, "Occurrence threshold for probability columns (default 0.5)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--pred-key", o->pred_key, "Key column of the predictions (default: name, frame, image or file)");
  sub->add_option("--label-key", o->label_key,
                  "Key column of the labels (default: name, frame, image, file, else the first)");
  sub->add_option("--match", o->match, "How rows pair: auto (default), exact, stem (file names) or frame (last number)")
      ->check(CLI::IsMember({"auto", "exact", "stem", "frame"}));
  sub->add_option("--json", o->json, "Write the scores as JSON here");
  sub->callback([o, &action] { action = [o] { return run_aus(*o); }; });
}

}  // namespace

void register_eval(CLI::App& app, Action& action) {
  CLI::App* eval = app.add_subcommand("eval", "Score results: NoW / BU-3DFE geometry, AU occurrence F1");
  eval->require_subcommand(1);
  register_geometry(*eval, action);
  register_aus(*eval, action);
}

}  // namespace auface::app
