#include "trainer/dataset.h"

#include <algorithm>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "error.h"
#include "frontend/prepare.h"
#include "io/atomic_file.h"
#include "io/image.h"
#include "io/landmarks.h"

namespace fs = std::filesystem;

namespace auface::train {

namespace {

std::string resolve(const fs::path& dir, const std::string& p) {
  if (p.empty()) return p;
  const fs::path q(p);
  return (q.is_absolute() ? q : dir / q).lexically_normal().string();
}

std::string relative(const fs::path& dir, const std::string& p) {
  if (p.empty()) return p;
  return fs::absolute(fs::path(p)).lexically_normal().lexically_relative(dir.lexically_normal()).string();
}

Sample parse_row(const nlohmann::json& j, const fs::path& dir) {
  if (!j.is_object()) throw InputError("a row must be a JSON object");
  static const char* known[] = {"image", "subject", "sequence", "frame", "landmarks", "landmarks5",
                                "mask",  "au",      "params",   "split", "fold"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::none_of(std::begin(known), std::end(known), [&](const char* k) { return it.key() == k; }))
      throw InputError("unknown key '" + it.key() + "'");
  Sample s;
  if (!j.contains("image") || !j["image"].is_string()) throw InputError("'image' (a path) is missing");
  s.image = resolve(dir, j["image"]);
  s.subject = j.value("subject", std::string());
  s.sequence = j.value("sequence", s.subject);
  s.frame = j.value("frame", int64_t(0));
  if (j.contains("landmarks")) {
    const auto& l = j["landmarks"];
    if (l.is_string()) {
      s.landmarks_file = resolve(dir, l);
    } else if (l.is_array()) {
      for (const auto& x : l) s.landmarks.push_back(x.get<float>());
      if (s.landmarks.size() != size_t(2 * model::kLandmarks))
        throw InputError("'landmarks' needs 136 numbers (68 x, y)");
    } else {
      throw InputError("'landmarks' must be a .pts path or 136 numbers");
    }
  }
  if (j.contains("landmarks5")) {
    const auto& l = j["landmarks5"];
    if (!l.is_array() || l.size() != 10) throw InputError("'landmarks5' needs 10 numbers (5 x, y)");
    for (const auto& x : l) {
      if (!x.is_number()) throw InputError("'landmarks5' needs 10 numbers (5 x, y)");
      s.landmarks5.push_back(x.get<float>());
    }
  }
  s.mask = resolve(dir, j.value("mask", std::string()));
  s.params = resolve(dir, j.value("params", std::string()));
  if (j.contains("au")) {
    if (!j["au"].is_object()) throw InputError("'au' must map FACS numbers to 0 / 1");
    for (auto it = j["au"].begin(); it != j["au"].end(); ++it) {
      int id = 0, v = 0;
      try {
        id = std::stoi(it.key());
        v = it.value().get<int>();
      } catch (const std::exception&) {
        throw InputError("'au' entry '" + it.key() + "' must be a FACS number with 0, 1 or 9");
      }
      if (v == 0 || v == 1)
        s.au[id] = v;
      else if (v != 9)
        throw InputError("'au' entry " + it.key() + " is " + std::to_string(v) + "; use 0, 1 or 9 (not coded)");
    }
  }
  s.split = j.value("split", std::string("train"));
  s.fold = j.value("fold", -1);
  return s;
}

uint64_t mix(uint64_t a, uint64_t b) {  // splitmix64 of a combination: a seed per (seed, epoch, ...)
  uint64_t z = a * 0x9E3779B97F4A7C15ull + b + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// A permutation of n by Fisher-Yates with a fixed generator (std::shuffle's algorithm is not
// specified across standard libraries; this one is).
std::vector<size_t> permutation(size_t n, uint64_t seed) {
  std::vector<size_t> p(n);
  for (size_t i = 0; i < n; ++i) p[i] = i;
  std::mt19937_64 g(seed);
  for (size_t i = n; i > 1; --i) std::swap(p[i - 1], p[size_t(g() % i)]);
  return p;
}

}  // namespace

Manifest Manifest::select(const std::string& split, int fold) const {
  Manifest out{path, {}};
  for (const auto& r : rows)
    if ((split.empty() || r.split == split) && (fold < 0 || r.fold == fold)) out.rows.push_back(r);
  return out;
}

Manifest read_manifest(const std::string& path) {
  if (!io::path_exists(path))
    throw InputError("manifest '" + path + "' cannot be read (make one with `auface synth` or see docs/datasets.md)");
  std::istringstream in(io::read_text_file(path, io::kMaxLargeText, "manifest"));
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  Manifest m{path, {}};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      m.rows.push_back(parse_row(nlohmann::json::parse(line), dir));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path + ":" + std::to_string(n) + ": " + e.what());
    } catch (const InputError& e) { throw InputError(path + ":" + std::to_string(n) + ": " + e.what()); }
  }
  if (m.rows.empty()) throw InputError("manifest '" + path + "' has no rows");
  return m;
}

void write_manifest(const std::string& path, const std::vector<Sample>& rows) {
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  io::write_atomically(path, [&](std::ostream& out) {
    for (const auto& s : rows) {
      nlohmann::json j = {
          {"image", relative(dir, s.image)}, {"subject", s.subject}, {"sequence", s.sequence}, {"frame", s.frame}};
      if (!s.landmarks_file.empty())
        j["landmarks"] = relative(dir, s.landmarks_file);
      else if (!s.landmarks.empty())
        j["landmarks"] = s.landmarks;
      if (!s.landmarks5.empty()) j["landmarks5"] = s.landmarks5;
      if (!s.mask.empty()) j["mask"] = relative(dir, s.mask);
      if (!s.params.empty()) j["params"] = relative(dir, s.params);
      if (!s.au.empty()) {
        nlohmann::json au = nlohmann::json::object();
        for (const auto& [id, v] : s.au) au[std::to_string(id)] = v;
        j["au"] = au;
      }
      j["split"] = s.split;
      if (s.fold >= 0) j["fold"] = s.fold;
      out << j.dump() << "\n";
    }
  });
}

Sampling sampling_from_name(const std::string& s) {
  if (s == "plain") return Sampling::Plain;
  if (s == "triplets") return Sampling::Triplets;
  if (s == "labelled") return Sampling::Labelled;
  throw InputError("sampling '" + s + "' is unknown (plain, triplets, labelled)");
}

Sampler::Sampler(const Manifest& m, Sampling kind, int64_t batch, int64_t group, uint64_t seed)
    : kind_(kind), batch_(batch), group_(group), seed_(seed) {
  if (batch < 1) throw InputError("sampler: the batch must be >= 1");
  if (kind == Sampling::Triplets) {
    if (group < 2 || batch % group)
      throw InputError("sampler: triplet batches need a group >= 2 dividing the batch of " + std::to_string(batch));
    std::map<std::string, std::vector<size_t>> by;
    for (size_t i = 0; i < m.rows.size(); ++i) by[m.rows[i].subject].push_back(i);
    for (auto& [s, rows] : by)
      if (int64_t(rows.size()) >= group) subjects_.push_back(rows);
    if (int64_t(subjects_.size()) < batch / group)
      throw InputError("sampler: " + std::to_string(subjects_.size()) + " subjects with >= " + std::to_string(group) +
                       " images; a batch needs " + std::to_string(batch / group));
    return;
  }
  for (size_t i = 0; i < m.rows.size(); ++i)
    if (kind == Sampling::Plain || !m.rows[i].au.empty()) pool_.push_back(i);
  if (int64_t(pool_.size()) < batch)
    throw InputError("sampler: " + std::to_string(pool_.size()) + (kind == Sampling::Labelled ? " AU-labelled" : "") +
                     " rows for a batch of " + std::to_string(batch));
}

int64_t Sampler::batches_per_epoch() const {
  if (kind_ == Sampling::Triplets) return int64_t(subjects_.size()) / (batch_ / group_);
  return int64_t(pool_.size()) / batch_;
}

std::vector<size_t> Sampler::batch(int64_t index) const {
  const int64_t per = batches_per_epoch(), epoch = index / per, in = index % per;
  std::vector<size_t> out;
  if (kind_ == Sampling::Triplets) {
    const auto order = permutation(subjects_.size(), mix(seed_, uint64_t(epoch)));
    const int64_t groups = batch_ / group_;
    for (int64_t g = 0; g < groups; ++g) {
      const size_t s = order[size_t(in * groups + g)];
      const auto pick = permutation(subjects_[s].size(), mix(mix(seed_, uint64_t(epoch)), s + 1));
      for (int64_t k = 0; k < group_; ++k) out.push_back(subjects_[s][pick[size_t(k)]]);
    }
    return out;
  }
  const auto order = permutation(pool_.size(), mix(seed_, uint64_t(epoch)));
  for (int64_t k = 0; k < batch_; ++k) out.push_back(pool_[order[size_t(in * batch_ + k)]]);
  return out;
}

Batch load_batch(const Manifest& m, const std::vector<size_t>& rows, const model::FaceModel& fm, const LoadOptions& o) {
  frontend::PrepareOptions po;
  po.size = o.size;
  po.align = o.align;
  po.skin_mask = o.skin_mask;
  const size_t n = rows.size();
  std::vector<frontend::PreparedFace> faces(n);
  std::vector<std::vector<float>> labels(n);
  std::vector<std::string> errors(n);
  std::vector<std::exception_ptr> failures(n);  // anything else (out of memory, ...), rethrown as it was
  auto load = [&](size_t i) {
    const Sample& s = m.rows.at(rows[i]);
    try {
      const io::Image photo = io::read_image_rgb(s.image);
      if (s.landmarks.empty() && s.landmarks_file.empty())
        throw InputError("no landmarks (`auface data landmarks MANIFEST` detects them)");
      const std::vector<float> lm = s.landmarks.empty() ? io::read_landmarks(s.landmarks_file) : s.landmarks;
      frontend::PreparedFace f = frontend::prepare_face(photo, lm, po);
      if (!o.skin_mask && !s.mask.empty()) {
        const io::Image mk = io::read_image_rgb(s.mask);
        if (mk.width != f.crop.width || mk.height != f.crop.height)
          throw InputError("mask '" + s.mask + "' is not the crop's size");
        f.mask.assign(size_t(mk.width * mk.height), 0.0f);
        for (size_t k = 0; k < f.mask.size(); ++k) f.mask[k] = mk.pixels[k * size_t(mk.channels)];
      }
      labels[i].assign(fm.au_ids.size(), 9.0f);
      for (size_t k = 0; k < fm.au_ids.size(); ++k) {
        const auto it = s.au.find(fm.au_ids[k]);
        if (it != s.au.end()) labels[i][k] = float(it->second);
      }
      faces[i] = std::move(f);
    } catch (const InputError& e) {
      errors[i] = m.path + ": row " + std::to_string(rows[i] + 1) + " (" + s.image + "): " + e.what();
    } catch (...) { failures[i] = std::current_exception(); }
  };
  const size_t threads =
      std::min<size_t>(n, o.threads > 0 ? size_t(o.threads) : std::max(1u, std::thread::hardware_concurrency()));
  if (threads <= 1) {
    for (size_t i = 0; i < n; ++i) load(i);
  } else {
    std::vector<std::thread> pool;
    for (size_t t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        for (size_t i = t; i < n; i += threads) load(i);
      });
    for (auto& th : pool) th.join();
  }
  for (size_t i = 0; i < n; ++i) {
    if (failures[i]) std::rethrow_exception(failures[i]);
    if (!errors[i].empty()) throw InputError(errors[i]);
  }
  Batch b;
  for (size_t i = 0; i < n; ++i) {
    b.images.push_back(std::move(faces[i].crop));
    b.landmarks.push_back(std::move(faces[i].landmarks));
    b.masks.push_back(std::move(faces[i].mask));
    b.au_labels.push_back(std::move(labels[i]));
  }
  return b;
}

}  // namespace auface::train
