#include "data/importers.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>

#include "au/labels.h"
#include "error.h"
#include "io/atomic_file.h"
#include "io/video.h"

namespace auface::data {

namespace fs = std::filesystem;

namespace {

// The last run of digits in a name as a number ("0042" -> 42, "F001_T1_12" -> 12); -1 if none.
int64_t last_number(const std::string& name) {
  const std::string k = au::match_key(name, au::Match::Frame);
  if (k.empty() || k.size() > 15) return -1;
  return std::stoll(k);
}

// The first of root/<candidate> that is a folder and satisfies `ok`; "" when none does.
template <class Ok>
fs::path find_folder(const fs::path& root, std::initializer_list<const char*> candidates, Ok ok) {
  for (const char* c : candidates) {
    const fs::path p = std::string(c).empty() ? root : root / c;
    if (io::is_folder(p) && ok(p)) return p;
  }
  return {};
}

// The folders of `dir`, sorted by name (none when it cannot be listed).
std::vector<fs::path> subfolders(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (io::is_folder(e.path())) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

bool is_bp4d_subject(const std::string& n) {
  return n.size() == 4 && (n[0] == 'F' || n[0] == 'M') &&
         std::all_of(n.begin() + 1, n.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

bool has_subject_folders(const fs::path& dir) {
  for (const auto& d : subfolders(dir))
    if (is_bp4d_subject(d.filename().string())) return true;
  return false;
}

// "F001_T1.csv": BP4D's occurrence labels of one subject and task.
bool is_bp4d_label_file(const fs::path& p) {
  const std::string n = p.filename().string();
  return p.extension() == ".csv" && n.size() > 5 && is_bp4d_subject(n.substr(0, 4)) && n[4] == '_';
}

std::vector<fs::path> label_files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (is_bp4d_label_file(e.path())) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

bool has_label_files(const fs::path& dir) { return !label_files_in(dir).empty(); }

// "N kind (e.g. a, b, c)" notes, a few examples per kind.
struct Examples {
  std::map<std::string, std::vector<std::string>> by_kind;
  void add(ImportReport& r, const std::string& kind, const std::string& example, int64_t n = 1) {
    r.add(kind, n);
    auto& v = by_kind[kind];
    if (v.size() < 3) v.push_back(example);
  }
  void write(ImportReport& r) const {
    for (const auto& [kind, ex] : by_kind) {
      std::string line = std::to_string(r.counts.at(kind)) + " " + kind + " (e.g. ";
      for (size_t i = 0; i < ex.size(); ++i) line += (i ? ", " : "") + ex[i];
      r.notes.push_back(line + ")");
    }
  }
};

// Whitespace-separated lines of a text file, bounded.
std::vector<std::vector<std::string>> words_per_line(const fs::path& file, const std::string& what) {
  std::istringstream in(io::read_text_file(file.string(), io::kMaxLargeText, what));
  std::vector<std::vector<std::string>> out;
  for (std::string line; std::getline(in, line);) {
    std::istringstream ws(line);
    std::vector<std::string> w;
    for (std::string x; ws >> x;) w.push_back(x);
    out.push_back(std::move(w));
  }
  return out;
}

}  // namespace

const std::vector<std::vector<std::string>>& bp4d_folds() {
  // JAA-Net (Shao et al., ECCV 2018) and ME-GraphAU (Luo et al., IJCAI 2022) use these three
  // subject-exclusive parts of BP4D's 41 subjects (docs/datasets.md).
  static const std::vector<std::vector<std::string>> folds = {
      {"F001", "M007", "F018", "F008", "F002", "M004", "F010", "F009", "M012", "M001", "F016", "M014", "F023", "M008"},
      {"M011", "F003", "M010", "M002", "F005", "F022", "M018", "M017", "F013", "M016", "F020", "F011", "M013", "M005"},
      {"F007", "F015", "F006", "F019", "M006", "M009", "F012", "M003", "F004", "F021", "F017", "M015", "F014"}};
  return folds;
}

std::vector<Sample> import_bp4d(const std::string& root_arg, const Bp4dOptions& o, ImportReport& report) {
  report.dataset = "BP4D";
  if (o.every < 1) throw InputError("import-bp4d: --every must be 1 or more");
  if (o.test_fold < -1 || o.test_fold > 2) throw InputError("import-bp4d: --test-fold must be 0, 1 or 2");
  const fs::path root(root_arg);
  if (!io::is_folder(root))
    throw InputError("import-bp4d: '" + root_arg + "' is not a folder (give BP4D's root folder)");
  const fs::path images = !o.images.empty()
                              ? fs::path(o.images)
                              : find_folder(root, {"", "BP4D-training", "BP4D_training", "2D"}, has_subject_folders);
  const fs::path labels = !o.labels.empty()
                              ? fs::path(o.labels)
                              : find_folder(root, {"AUCoding/AU_OCC", "AU_OCC", "AUCoding", ""}, has_label_files);
  if (images.empty() || !has_subject_folders(images))
    throw InputError("import-bp4d: no frame folders <subject>/<task>/ (F001/T1/...) under '" + root_arg +
                     "' or its BP4D-training folder; give them with --images DIR");
  const std::vector<fs::path> label_files = labels.empty() ? std::vector<fs::path>{} : label_files_in(labels);
  if (label_files.empty())
    throw InputError("import-bp4d: no occurrence label files <subject>_<task>.csv (F001_T1.csv) under '" + root_arg +
                     "/AUCoding/AU_OCC'; give their folder with --labels DIR");
  std::map<std::string, int> fold_of;
  for (size_t f = 0; f < bp4d_folds().size(); ++f)
    for (const auto& s : bp4d_folds()[f]) fold_of[s] = int(f);

  Examples ex;
  std::vector<Sample> rows;
  std::set<std::string> subjects;
  for (const fs::path& lf : label_files) {
    const std::string stem = lf.stem().string();  // F001_T1
    const std::string subject = stem.substr(0, 4), task = stem.substr(5);
    const au::AuTable t = au::read_au_table(lf.string(), au::Role::Labels);
    const fs::path seq_dir = images / subject / task;
    if (!io::is_folder(seq_dir)) {
      ex.add(report, "label files without a frame folder (skipped)", lf.filename().string());
      continue;
    }
    std::map<int64_t, std::string> frames;
    for (const std::string& f : io::frame_files(seq_dir.string(), {}))
      frames.emplace(last_number(fs::path(f).stem().string()), f);
    std::set<int64_t> used;
    int64_t kept = 0;
    for (size_t r = 0; r < t.keys.size(); ++r) {
      const int64_t frame = last_number(t.keys[r]);
      if (frame < 0) {
        ex.add(report, "label rows without a frame number (skipped)",
               lf.filename().string() + " line " + std::to_string(t.lines[r]));
        continue;
      }
      const auto it = frames.find(frame);
      if (it == frames.end()) {
        ex.add(report, "labelled frames without an image (skipped)", stem + " frame " + std::to_string(frame));
        continue;
      }
      used.insert(frame);
      if (kept++ % o.every) continue;
      Sample s;
      s.image = fs::absolute(it->second).lexically_normal().string();
      s.subject = subject;
      s.sequence = stem;
      s.frame = frame;
      for (size_t k = 0; k < t.aus.size(); ++k)
        if (t.value(r, k) != au::kNotCoded) s.au[t.aus[k]] = t.value(r, k);
      const auto f = fold_of.find(subject);
      s.fold = f == fold_of.end() ? -1 : f->second;
      s.split = o.test_fold >= 0 && s.fold == o.test_fold ? "test" : "train";
      if (f == fold_of.end()) ex.add(report, "rows of subjects outside the fold lists (fold -1)", subject);
      if (s.au.empty()) report.add("rows with no AU coded");
      subjects.insert(subject);
      rows.push_back(std::move(s));
    }
    const int64_t unlabelled = int64_t(frames.size()) - int64_t(used.size());
    if (unlabelled > 0)
      ex.add(report, "frames without a label row (not imported)", stem + ": " + std::to_string(unlabelled), unlabelled);
  }
  if (rows.empty())
    throw InputError("import-bp4d: no labelled frame of '" + labels.string() + "' has its image under '" +
                     images.string() + "'");
  ex.write(report);
  report.counts["rows"] = int64_t(rows.size());
  report.counts["subjects"] = int64_t(subjects.size());
  report.counts["label files"] = int64_t(label_files.size());
  return rows;
}

namespace {

// CelebA's landmark list: line 1 the count, line 2 the 10 column names, then "name x y x y ...";
// its pixel coordinates are integers at pixel centres: +0.5 to auface's convention.
std::map<std::string, std::vector<float>> read_celeba_landmarks(const fs::path& landmarks) {
  std::map<std::string, std::vector<float>> five;
  const auto lines = words_per_line(landmarks, "CelebA landmark list");
  for (size_t i = 2; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    if (lines[i].size() != 11)
      throw InputError("'" + landmarks.string() + "' line " + std::to_string(i + 1) +
                       ": expected a name and 10 numbers");
    std::vector<float> p;
    for (size_t k = 1; k < 11; ++k) {
      try {
        p.push_back(std::stof(lines[i][k]) + 0.5f);
      } catch (const std::exception&) {
        throw InputError("'" + landmarks.string() + "' line " + std::to_string(i + 1) + ": '" + lines[i][k] +
                         "' is not a number");
      }
    }
    five[lines[i][0]] = p;
  }
  return five;
}

// CelebA's partition list: "name 0|1|2" for train, val and test.
std::map<std::string, std::string> read_celeba_partition(const fs::path& partition) {
  std::map<std::string, std::string> split_of;
  const auto lines = words_per_line(partition, "CelebA partition list");
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    if (lines[i].size() != 2 || (lines[i][1] != "0" && lines[i][1] != "1" && lines[i][1] != "2"))
      throw InputError("'" + partition.string() + "' line " + std::to_string(i + 1) +
                       ": expected a name and 0, 1 or 2");
    split_of[lines[i][0]] = lines[i][1] == "0" ? "train" : lines[i][1] == "1" ? "val" : "test";
  }
  return split_of;
}

}  // namespace

std::vector<Sample> import_celeba(const std::string& root_arg, const CelebaOptions& o, ImportReport& report) {
  report.dataset = "CelebA";
  const fs::path root(root_arg);
  if (!io::is_folder(root))
    throw InputError("import-celeba: '" + root_arg + "' is not a folder (give CelebA's root folder)");
  auto find_file = [&](const std::string& name) -> fs::path {
    for (const char* sub : {"", "Anno", "Eval", "Img"})
      if (io::is_file(root / sub / name)) return root / sub / name;
    return {};
  };
  auto find_images = [&](const std::string& name) {
    return find_folder(root, {"", "Img"}, [&](const fs::path& p) { return io::is_folder(p / name); });
  };
  fs::path images;
  bool aligned = true;
  if (o.images != "auto" && o.images != "aligned" && o.images != "wild")
    throw InputError("import-celeba: --images must be auto, aligned or wild (got '" + o.images + "')");
  if (o.images != "wild" && !find_images("img_align_celeba").empty())
    images = find_images("img_align_celeba") / "img_align_celeba";
  if (images.empty() && o.images != "aligned" && !find_images("img_celeba").empty()) {
    images = find_images("img_celeba") / "img_celeba";
    aligned = false;
  }
  if (images.empty())
    throw InputError("import-celeba: no " +
                     std::string(o.images == "wild"      ? "img_celeba"
                                 : o.images == "aligned" ? "img_align_celeba"
                                                         : "img_align_celeba or img_celeba") +
                     " folder in '" + root_arg + "' or its Img folder");
  const fs::path identity = find_file("identity_CelebA.txt");
  if (identity.empty())
    throw InputError("import-celeba: identity_CelebA.txt not found in '" + root_arg +
                     "' (or Anno/): it gives the subjects that triplets need");
  const fs::path landmarks = find_file(aligned ? "list_landmarks_align_celeba.txt" : "list_landmarks_celeba.txt");
  const fs::path partition = find_file("list_eval_partition.txt");
  std::map<std::string, std::vector<float>> five;
  if (!landmarks.empty()) {
    five = read_celeba_landmarks(landmarks);
  } else {
    report.notes.push_back(std::string("no ") +
                           (aligned ? "list_landmarks_align_celeba.txt" : "list_landmarks_celeba.txt") +
                           ": rows have no 5-point landmarks (`auface data landmarks` takes the largest face)");
  }
  std::map<std::string, std::string> split_of;
  if (!partition.empty()) {
    split_of = read_celeba_partition(partition);
  } else {
    report.notes.push_back("no list_eval_partition.txt: every row is split 'train'");
  }
  Examples ex;
  std::vector<Sample> rows;
  std::set<std::string> subjects;
  const auto lines = words_per_line(identity, "CelebA identity list");
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    if (lines[i].size() != 2 || last_number(lines[i][1]) < 0)
      throw InputError("'" + identity.string() + "' line " + std::to_string(i + 1) +
                       ": expected an image name and an identity number");
    const std::string& name = lines[i][0];
    // The aligned set is also distributed as PNG (img_align_celeba_png): the listed .jpg name
    // or the same stem as .png.
    fs::path image = images / name;
    if (!io::is_file(image) && io::is_file(fs::path(image).replace_extension(".png"))) image.replace_extension(".png");
    if (!io::is_file(image)) {
      ex.add(report, "listed images not found (skipped)", name);
      continue;
    }
    Sample s;
    s.image = fs::absolute(image).lexically_normal().string();
    s.subject = "celeba_" + lines[i][1];
    s.sequence = s.subject;
    s.frame = 0;
    const auto f = five.find(name);
    if (f != five.end())
      s.landmarks5 = f->second;
    else if (!five.empty())
      ex.add(report, "images without 5-point landmarks", name);
    const auto sp = split_of.find(name);
    if (sp != split_of.end())
      s.split = sp->second;
    else if (!split_of.empty())
      ex.add(report, "images without a partition (split train)", name);
    subjects.insert(s.subject);
    rows.push_back(std::move(s));
  }
  if (rows.empty())
    throw InputError("import-celeba: none of the images of '" + identity.string() + "' is in '" + images.string() +
                     "'");
  ex.write(report);
  report.counts["rows"] = int64_t(rows.size());
  report.counts["subjects"] = int64_t(subjects.size());
  report.notes.push_back(std::string("images: ") + images.string() + (aligned ? " (aligned)" : " (in the wild)"));
  return rows;
}

std::vector<Sample> import_folder(const std::string& dir_arg, const FolderOptions& o, ImportReport& report) {
  report.dataset = "folder";
  const fs::path dir = fs::absolute(fs::path(dir_arg)).lexically_normal();
  if (!io::is_folder(dir)) throw InputError("import-folder: '" + dir_arg + "' is not a folder");
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (io::is_file(it->path()) && io::is_image_file(it->path().string())) files.push_back(it->path());
  if (ec) throw InputError("import-folder: cannot list '" + dir_arg + "': " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError("import-folder: no images (.png, .jpg, .tif, ...) under '" + dir_arg + "'");
  int level = o.subject_level;
  if (level < 0) {
    level = 0;
    for (const auto& f : files)
      if (f.parent_path() != dir) level = 1;
  }
  std::vector<Sample> rows;
  std::set<std::string> subjects;
  Examples ex;
  for (const auto& f : files) {
    const fs::path rel = f.lexically_relative(dir);
    std::vector<std::string> parts;
    for (const auto& p : rel.parent_path()) parts.push_back(p.string());
    Sample s;
    s.image = f.string();
    if (level == 0) {
      s.subject = fs::path(rel).replace_extension().string();
    } else if (int(parts.size()) >= level) {
      s.subject = parts[size_t(level - 1)];
    } else {
      s.subject = fs::path(rel).replace_extension().string();
      ex.add(report, "images above the subject level (each its own subject)", rel.string());
    }
    s.sequence = rel.parent_path().empty() ? s.subject : rel.parent_path().string();
    s.frame = std::max<int64_t>(0, last_number(f.stem().string()));
    const fs::path pts = fs::path(f).replace_extension(".pts");
    if (io::is_file(pts))
      s.landmarks_file = pts.string();
    else
      report.add("images without a .pts beside them");
    subjects.insert(s.subject);
    rows.push_back(std::move(s));
  }
  if (!o.labels.empty()) {
    const au::AuTable t = au::read_au_table(o.labels, au::Role::Labels, o.label_key);
    const au::Match wanted = au::match_from_name(o.match);
    std::vector<std::string> keys;
    for (const auto& f : files) keys.push_back(f.lexically_relative(dir).string());
    std::vector<au::Match> rules = wanted == au::Match::Auto
                                       ? std::vector<au::Match>{au::Match::Exact, au::Match::Stem, au::Match::Frame}
                                       : std::vector<au::Match>{wanted};
    std::map<std::string, size_t> index;
    au::Match used = rules.back();
    for (au::Match rule : rules) {
      index.clear();
      for (size_t r = 0; r < t.keys.size(); ++r) {
        const std::string k = au::match_key(t.keys[r], rule);
        if (!k.empty() && !index.emplace(k, r).second)
          throw InputError("'" + o.labels + "' line " + std::to_string(t.lines[r]) + ": the row key '" + t.keys[r] +
                           "' repeats under " + au::match_name(rule) +
                           " matching; give --match exact or a --label-key column that names each image once");
      }
      used = rule;
      if (std::any_of(keys.begin(), keys.end(),
                      [&](const std::string& k) { return index.count(au::match_key(k, rule)) > 0; }))
        break;
    }
    int64_t paired = 0;
    for (size_t i = 0; i < rows.size(); ++i) {
      const auto it = index.find(au::match_key(keys[i], used));
      if (it == index.end()) continue;
      ++paired;
      for (size_t k = 0; k < t.aus.size(); ++k)
        if (t.value(it->second, k) != au::kNotCoded) rows[i].au[t.aus[k]] = t.value(it->second, k);
    }
    if (paired == 0)
      throw InputError("import-folder: no row of '" + o.labels + "' names an image under '" + dir_arg + "' (tried " +
                       (wanted == au::Match::Auto ? std::string("exact, stem and frame") : au::match_name(wanted)) +
                       " matching of its key column '" + t.key_column + "')");
    report.counts["rows with labels"] = paired;
    report.notes.push_back(std::string("labels paired by ") + au::match_name(used) +
                           " keys: " + std::to_string(paired) + " of " + std::to_string(rows.size()) + " images");
  }
  ex.write(report);
  report.counts["rows"] = int64_t(rows.size());
  report.counts["subjects"] = int64_t(subjects.size());
  return rows;
}

std::vector<Sample> merge_manifests(const std::vector<std::string>& paths, const std::string& split,
                                    ImportReport& report) {
  report.dataset = "merged";
  if (paths.size() < 2) throw InputError("data merge: give two or more manifests");
  std::vector<Manifest> in;
  std::map<std::string, std::set<size_t>> users;  // subject -> inputs that name it
  for (size_t i = 0; i < paths.size(); ++i) {
    in.push_back(read_manifest(paths[i]).select(split));
    if (in.back().rows.empty())
      throw InputError("data merge: '" + paths[i] + "' has no rows" +
                       (split.empty() ? "" : " of split '" + split + "'"));
    for (const auto& r : in.back().rows) users[r.subject].insert(i);
  }
  // The names that tell the inputs apart: their file stems, "_<position>" added where stems repeat.
  std::map<std::string, int> stem_count;
  for (const auto& p : paths) stem_count[fs::path(p).stem().string()]++;
  std::vector<Sample> rows;
  std::set<std::string> subjects;
  Examples ex;
  for (size_t i = 0; i < in.size(); ++i) {
    std::string stem = fs::path(paths[i]).stem().string();
    if (stem_count[stem] > 1) stem += "_" + std::to_string(i + 1);
    for (Sample r : in[i].rows) {
      if (r.source.empty()) r.source = stem;  // mixed sampling draws shares by source
      if (users[r.subject].size() > 1) {
        ex.add(report, "rows whose subject id another input also uses (renamed <manifest stem>/<id>)",
               stem + "/" + r.subject);
        r.subject = stem + "/" + r.subject;
        r.sequence = stem + "/" + r.sequence;
      }
      subjects.insert(r.subject);
      rows.push_back(std::move(r));
    }
    report.notes.push_back(paths[i] + ": " + std::to_string(in[i].rows.size()) + " rows");
  }
  ex.write(report);
  report.counts["rows"] = int64_t(rows.size());
  report.counts["subjects"] = int64_t(subjects.size());
  return rows;
}

ManifestInfo describe(const Manifest& m, bool check_files) {
  ManifestInfo info;
  info.rows = int64_t(m.rows.size());
  std::set<std::string> subjects, sequences;
  std::map<int, std::set<std::string>> fold_subjects;
  std::set<int> aus;
  for (const auto& r : m.rows)
    for (const auto& [id, v] : r.au) aus.insert(id);
  for (const auto& r : m.rows) {
    subjects.insert(r.subject);
    sequences.insert(r.sequence);
    info.splits[r.split]++;
    if (r.fold >= 0) {
      info.folds[r.fold].first++;
      fold_subjects[r.fold].insert(r.subject);
    }
    for (int id : aus) {
      const auto it = r.au.find(id);
      auto& a = info.aus[id];
      if (it == r.au.end())
        a.not_coded++;
      else if (it->second == 1)
        a.positive++;
      else
        a.negative++;
    }
    if (!r.landmarks.empty())
      info.landmarks_inline++;
    else if (!r.landmarks_file.empty())
      info.landmarks_file++;
    else if (!r.landmarks5.empty())
      info.landmarks5_only++;
    else
      info.landmarks_none++;
    if (check_files) {
      if (!io::is_file(r.image)) {
        info.missing_images++;
        if (info.missing_examples.size() < 5) info.missing_examples.push_back(r.image);
      }
      if (!r.landmarks_file.empty() && !io::is_file(r.landmarks_file)) {
        info.missing_landmark_files++;
        if (info.missing_examples.size() < 5) info.missing_examples.push_back(r.landmarks_file);
      }
    }
  }
  info.subjects = int64_t(subjects.size());
  info.sequences = int64_t(sequences.size());
  for (auto& [f, s] : fold_subjects) info.folds[f].second = int64_t(s.size());
  return info;
}

}  // namespace auface::data
