// auface data: training manifests from datasets as they are distributed (BP4D, CelebA, a
// folder of images), what a manifest holds, and the 68 landmarks its rows lack.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "data/importers.h"
#include "error.h"
#include "frontend/detect.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/landmarks.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

// A manifest destination: a file name, not a folder; an existing one only with --overwrite.
void check_destination(const std::string& out, bool overwrite) {
  if (io::is_folder(out))
    throw InputError("data: '" + out + "' is a folder; give the manifest's file name (e.g. " + out +
                     "/manifest.jsonl)");
  if (io::path_exists(out) && !overwrite)
    throw InputError("data: '" + out + "' exists; give --overwrite to replace it");
  const fs::path parent = fs::absolute(fs::path(out)).parent_path();
  if (!io::is_folder(parent)) throw InputError("data: the folder of '" + out + "' does not exist");
}

void print_report(const data::ImportReport& r, const std::string& out) {
  std::printf("%s: %lld rows, %lld subjects -> %s\n", r.dataset.c_str(), (long long)r.counts.at("rows"),
              (long long)r.counts.at("subjects"), out.c_str());
  for (const auto& n : r.notes) std::printf("  %s\n", n.c_str());
}

struct ImportCommon {
  std::string out;
  bool overwrite = false;
};

void add_import_common(CLI::App& c, ImportCommon& o) {
  c.add_option("-o,--output", o.out, "The manifest to write (JSON Lines; paths relative to its folder)")->required();
  c.add_flag("--overwrite", o.overwrite, "Replace an existing manifest");
}

// Runs an importer into a manifest: the destination checked first, the rows written at once.
template <class Import>
Action import_action(std::shared_ptr<ImportCommon> common, Import import) {
  return [common, import] {
    check_destination(common->out, common->overwrite);
    data::ImportReport report;
    const std::vector<data::Sample> rows = import(report);
    data::write_manifest(common->out, rows);
    print_report(report, common->out);
    return 0;
  };
}

void register_import_bp4d(CLI::App& data, Action& action) {
  struct Opt : ImportCommon {
    std::string root;
    data::Bp4dOptions bp4d;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* c = data.add_subcommand("import-bp4d",
                                    "BP4D-Spontaneous: frames + AU_OCC label CSVs, with the 3 subject-exclusive folds");
  c->add_option("ROOT", o->root, "BP4D's folder (holding BP4D-training/ or F001/..., and AUCoding/AU_OCC/)")
      ->required();
  add_import_common(*c, *o);
  c->add_option("--images", o->bp4d.images,
                "The folder of <subject>/<task>/ frame folders (default: found under ROOT)");
  c->add_option("--labels", o->bp4d.labels,
                "The folder of <subject>_<task>.csv occurrence labels (default: ROOT/AUCoding/AU_OCC)");
  c->add_option("--every", o->bp4d.every, "Keep one labelled frame in K per sequence")->check(positive());
  c->add_option("--test-fold", o->bp4d.test_fold,
                "Mark that fold's subjects (0, 1, 2) as split 'test', the rest 'train'")
      ->check(CLI::Range(0, 2));
  c->callback([o, &action] {
    action = import_action(o, [o](data::ImportReport& r) { return data::import_bp4d(o->root, o->bp4d, r); });
  });
}

void register_import_celeba(CLI::App& data, Action& action) {
  struct Opt : ImportCommon {
    std::string root;
    data::CelebaOptions celeba;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* c = data.add_subcommand("import-celeba",
                                    "CelebA: images, identities (subjects for triplets), 5 landmarks, partition");
  c->add_option("ROOT", o->root, "CelebA's folder (img_align_celeba/ or Img/, Anno/, Eval/)")->required();
  add_import_common(*c, *o);
  c->add_option("--images", o->celeba.images,
                "auto (aligned if present), aligned (img_align_celeba) or wild (img_celeba)");
  c->callback([o, &action] {
    action = import_action(o, [o](data::ImportReport& r) { return data::import_celeba(o->root, o->celeba, r); });
  });
}

void register_import_folder(CLI::App& data, Action& action) {
  struct Opt : ImportCommon {
    std::string dir;
    data::FolderOptions folder;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* c = data.add_subcommand(
      "import-folder", "A folder of images (.pts beside them), subjects from a folder level, optional AU labels");
  c->add_option("DIR", o->dir, "The folder (searched recursively)")->required();
  add_import_common(*c, *o);
  c->add_option(
       "--subject-level", o->folder.subject_level,
       "Which folder level below DIR names the subject (1: DIR/<subject>/...; 0: each image its own; default 1, "
       "or 0 when the images lie in DIR)")
      ->check(CLI::Range(0, 64));
  c->add_option("--labels", o->folder.labels, "AU labels: a CSV with BP4D (1, 2, ...) or OpenFace (AU01_c) columns");
  c->add_option("--match", o->folder.match, "How label rows name images: auto, exact (relative path), stem, frame");
  c->add_option("--label-key", o->folder.label_key, "The labels' column naming the image (default: the first)");
  c->callback([o, &action] {
    action = import_action(o, [o](data::ImportReport& r) { return data::import_folder(o->dir, o->folder, r); });
  });
}

void register_merge(CLI::App& data, Action& action) {
  struct Opt : ImportCommon {
    std::vector<std::string> inputs;
    std::string split;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* c = data.add_subcommand("merge", "Join manifests into one (e.g. CelebA + two BP4D folds for stage 3)");
  c->add_option("MANIFEST", o->inputs, "Two or more manifests, in order")->required();
  add_import_common(*c, *o);
  c->add_option("--split", o->split, "Keep only the rows of this split (e.g. train: BP4D imported with --test-fold)");
  c->callback([o, &action] {
    action = import_action(o, [o](data::ImportReport& r) { return data::merge_manifests(o->inputs, o->split, r); });
  });
}

struct InfoCommand {
  std::string manifest;
  bool json = false, no_files = false;
};

int run_info(const InfoCommand& o) {
  const data::Manifest m = data::read_manifest(o.manifest);
  const data::ManifestInfo info = data::describe(m, !o.no_files);
  nlohmann::json j = {{"manifest", o.manifest},
                      {"rows", info.rows},
                      {"subjects", info.subjects},
                      {"sequences", info.sequences},
                      {"splits", info.splits}};
  j["folds"] = nlohmann::json::array();
  for (const auto& [f, c2] : info.folds)
    j["folds"].push_back({{"fold", f}, {"rows", c2.first}, {"subjects", c2.second}});
  j["aus"] = nlohmann::json::array();
  for (const auto& [id, a] : info.aus) {
    const int64_t coded = a.positive + a.negative;
    j["aus"].push_back({{"au", id},
                        {"positive", a.positive},
                        {"negative", a.negative},
                        {"not_coded", a.not_coded},
                        {"base_rate", coded ? double(a.positive) / double(coded) : 0.0}});
  }
  j["landmarks"] = {{"inline", info.landmarks_inline},
                    {"file", info.landmarks_file},
                    {"only_5_points", info.landmarks5_only},
                    {"none", info.landmarks_none}};
  if (!o.no_files)
    j["missing"] = {{"images", info.missing_images},
                    {"landmark_files", info.missing_landmark_files},
                    {"examples", info.missing_examples}};
  if (o.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s: %lld rows, %lld subjects, %lld sequences\n", o.manifest.c_str(), (long long)info.rows,
              (long long)info.subjects, (long long)info.sequences);
  std::printf("splits:");
  for (const auto& [s, n] : info.splits) std::printf(" %s %lld", s.c_str(), (long long)n);
  std::printf("\n");
  for (const auto& [f, c2] : info.folds)
    std::printf("fold %d: %lld rows, %lld subjects\n", f, (long long)c2.first, (long long)c2.second);
  if (!info.aus.empty()) {
    std::printf("%-6s %9s %9s %10s %10s\n", "AU", "positive", "negative", "not coded", "base rate");
    for (const auto& [id, a] : info.aus) {
      const int64_t coded = a.positive + a.negative;
      std::printf("AU%-4d %9lld %9lld %10lld %9.1f%%\n", id, (long long)a.positive, (long long)a.negative,
                  (long long)a.not_coded, coded ? 100.0 * double(a.positive) / double(coded) : 0.0);
    }
  }
  std::printf("landmarks: %lld inline, %lld files, %lld only 5 points, %lld none%s\n", (long long)info.landmarks_inline,
              (long long)info.landmarks_file, (long long)info.landmarks5_only, (long long)info.landmarks_none,
              info.landmarks_none + info.landmarks5_only ? " (`auface data landmarks` detects the 68)" : "");
  if (!o.no_files) {
    std::printf("missing: %lld images, %lld landmark files\n", (long long)info.missing_images,
                (long long)info.missing_landmark_files);
    for (const auto& e : info.missing_examples) std::printf("  %s\n", e.c_str());
  }
  return 0;
}

void register_info(CLI::App& data, Action& action) {
  auto o = std::make_shared<InfoCommand>();
  CLI::App* c =
      data.add_subcommand("info", "What a manifest holds: rows, subjects, splits, folds, AU base rates, missing files");
  c->add_option("MANIFEST", o->manifest, "A manifest (JSON Lines)")->required();
  c->add_flag("--json", o->json, "Print JSON instead of text");
  c->add_flag("--no-file-check", o->no_files, "Do not look for the images and landmark files");
  c->callback([o, &action] { action = [o] { return run_info(*o); }; });
}

// The eye centres of a detection (iBUG 36-41, 42-47) against a row's 5 points (eyes first):
// the sum of distances under the better pairing.
double eye_distance_to(const frontend::DetectedFace& f, const std::vector<float>& five) {
  auto centre = [&](int a) {
    double x = 0, y = 0;
    for (int k = a; k < a + 6; ++k) x += f.landmarks[size_t(2 * k)], y += f.landmarks[size_t(2 * k + 1)];
    return std::pair<double, double>{x / 6, y / 6};
  };
  const auto l = centre(36), r = centre(42);
  auto d = [](std::pair<double, double> p, float x, float y) { return std::hypot(p.first - x, p.second - y); };
  return std::min(d(l, five[0], five[1]) + d(r, five[2], five[3]), d(l, five[2], five[3]) + d(r, five[0], five[1]));
}

struct DataLandmarksCommand {
  std::string manifest, out, cache, landmark_model;
  bool redo = false, quiet = false;
};

int run_data_landmarks(const DataLandmarksCommand& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string out = o.out.empty() ? o.manifest : o.out;
  if (io::is_folder(out)) throw InputError("data landmarks: '" + out + "' is a folder; give the manifest's file name");
  data::Manifest m = data::read_manifest(o.manifest);
  const fs::path base = fs::absolute(fs::path(o.manifest)).parent_path();
  const fs::path cache = o.cache.empty() ? base / "landmarks68" : fs::absolute(fs::path(o.cache));
  io::make_folder(cache, "the landmark cache (--cache)");
  frontend::FaceDetector detector(o.landmark_model.empty() ? frontend::default_landmark_model() : o.landmark_model);
  auto needs = [&](const data::Sample& r) { return o.redo || (r.landmarks.empty() && r.landmarks_file.empty()); };
  int64_t todo = 0, done = 0, kept = 0;
  std::vector<std::string> failures;
  for (const auto& r : m.rows) todo += needs(r);
  for (auto& r : m.rows) {
    if (!needs(r)) {
      ++kept;
      continue;
    }
    try {
      const io::Image img = io::read_image_rgb(r.image);
      const std::vector<frontend::DetectedFace> faces = detector.detect(img);
      if (faces.empty()) throw InputError("no face found");
      size_t best = 0;  // the largest, or the one the row's 5 points are on
      if (!r.landmarks5.empty()) {
        double bd = std::numeric_limits<double>::max();
        for (size_t f = 0; f < faces.size(); ++f)
          if (const double d = eye_distance_to(faces[f], r.landmarks5); d < bd) bd = d, best = f;
      }
      // The image's path below the manifest's folder, as the cache's (".." kept inside).
      std::string rel = fs::path(r.image).lexically_relative(base).replace_extension(".pts").string();
      for (size_t p; (p = rel.find("..")) != std::string::npos;) rel.replace(p, 2, "up");
      const fs::path pts = cache / rel;
      io::make_folder(pts.parent_path(), "the landmark cache (--cache)");
      io::write_pts(pts.string(), faces[best].landmarks);
      r.landmarks.clear();
      r.landmarks_file = pts.string();
      ++done;
    } catch (const InputError& e) {
      failures.push_back(r.image + ": " + e.what());  // the row keeps what it had
    }
    if (!o.quiet && (done + int64_t(failures.size())) % 200 == 0)
      std::fprintf(stderr, "data landmarks: %lld of %lld\n", (long long)(done + int64_t(failures.size())),
                   (long long)todo);
  }
  if (done == 0 && !failures.empty())
    throw InputError("data landmarks: no face was found in any of the " + std::to_string(failures.size()) +
                     " images (first: " + failures[0] + "); the manifest is unchanged");
  data::write_manifest(out, m.rows);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: %lld rows detected, %lld failed, %lld kept their landmarks (%.1f s) -> %s\n", o.manifest.c_str(),
              (long long)done, (long long)failures.size(), (long long)kept, s, out.c_str());
  for (size_t i = 0; i < failures.size() && i < 20; ++i) std::printf("  failed: %s\n", failures[i].c_str());
  if (failures.size() > 20) std::printf("  ... and %zu more\n", failures.size() - 20);
  return 0;
}

void register_data_landmarks(CLI::App& data, Action& action) {
  auto o = std::make_shared<DataLandmarksCommand>();
  CLI::App* c = data.add_subcommand("landmarks",
                                    "Detect the 68 landmarks of the rows that lack them (dlib), cached as .pts files");
  c->add_option("MANIFEST", o->manifest, "A manifest (JSON Lines)")->required();
  c->add_option("-o,--output", o->out, "The manifest to write (default: MANIFEST itself, replaced when done)");
  c->add_option("--cache", o->cache, "Folder for the .pts files (default: landmarks68/ beside the manifest)");
  c->add_option("--landmark-model", o->landmark_model,
                "dlib 68-point shape predictor (default: $AUFACE_LANDMARK_MODEL, else libdlib-data's)");
  c->add_flag("--redo", o->redo, "Detect every row again, also those with landmarks");
  c->add_flag("--quiet", o->quiet, "No progress output");
  c->callback([o, &action] { action = [o] { return run_data_landmarks(*o); }; });
}

}  // namespace

void register_data(CLI::App& app, Action& action) {
  CLI::App* data = app.add_subcommand(
      "data", "Training manifests: import BP4D, CelebA or a folder; merge; describe one; detect its landmarks");
  data->require_subcommand(1);
  register_import_bp4d(*data, action);
  register_import_celeba(*data, action);
  register_import_folder(*data, action);
  register_merge(*data, action);
  register_info(*data, action);
  register_data_landmarks(*data, action);
}

}  // namespace auface::app
