#include "data/dataset.h"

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
#include "render/face_params.h"

namespace fs = std::filesystem;

namespace auface::data {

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
                                "mask",  "au",      "params",   "split", "fold",      "source"};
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
  s.source = j.value("source", std::string());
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
      if (!s.source.empty()) j["source"] = s.source;
      out << j.dump() << "\n";
    }
  });
}

Sampling sampling_from_name(const std::string& s) {
  if (s == "plain") return Sampling::Plain;
  if (s == "triplets") return Sampling::Triplets;
  if (s == "labelled") return Sampling::Labelled;
  if (s == "mixed") return Sampling::Mixed;
  throw InputError("sampling '" + s + "' is unknown (plain, triplets, labelled, mixed)");
}

namespace {

// Units of a pool: each row alone (group 1), or each subject's rows when it has >= group.
std::vector<std::vector<size_t>> units_of(const Manifest& m, const std::vector<size_t>& rows, int64_t group) {
  std::vector<std::vector<size_t>> units;
  if (group <= 1) {
    for (size_t r : rows) units.push_back({r});
    return units;
  }
  std::map<std::string, std::vector<size_t>> by;
  for (size_t r : rows) by[m.rows[r].subject].push_back(r);
  for (auto& [s, rs] : by)
    if (int64_t(rs.size()) >= group) units.push_back(rs);
  return units;
}

// Largest-remainder split of `total` by `shares` (each >= 0, sum > 0).
std::vector<int64_t> apportion(int64_t total, const std::vector<double>& shares) {
  double sum = 0;
  for (double w : shares) sum += w;
  std::vector<int64_t> n(shares.size());
  std::vector<std::pair<double, size_t>> rest;
  int64_t given = 0;
  for (size_t i = 0; i < shares.size(); ++i) {
    const double exact = double(total) * shares[i] / sum;
    n[i] = int64_t(std::floor(exact));
    given += n[i];
    rest.push_back({-(exact - double(n[i])), i});  // largest remainder first, then by order
  }
  std::sort(rest.begin(), rest.end());
  for (size_t k = 0; given < total; ++k, ++given) ++n[rest[k % rest.size()].second];
  return n;
}

}  // namespace

Sampler::Sampler(const Manifest& m, Sampling kind, int64_t batch, int64_t group, uint64_t seed,
                 const std::map<std::string, double>& mix_shares)
    : batch_(batch), group_(kind == Sampling::Triplets || kind == Sampling::Mixed ? group : 1) {
  if (batch < 1) throw InputError("sampler: the batch must be >= 1");
  if (kind == Sampling::Triplets && group < 2)
    throw InputError("sampler: triplet batches need a group >= 2 (got " + std::to_string(group) + ")");
  if (group_ < 1 || batch % group_)
    throw InputError("sampler: the group of " + std::to_string(group_) + " must divide the batch of " +
                     std::to_string(batch));
  const int64_t groups = batch / group_;
  if (kind != Sampling::Mixed) {
    if (!mix_shares.empty()) throw InputError("sampler: shares per source need sampling: mixed");
    std::vector<size_t> rows;
    for (size_t i = 0; i < m.rows.size(); ++i)
      if (kind != Sampling::Labelled || !m.rows[i].au.empty()) rows.push_back(i);
    pools_.push_back(
        Pool{kind == Sampling::Labelled ? "AU-labelled rows" : "rows", units_of(m, rows, group_), groups, seed});
  } else {
    if (mix_shares.empty()) throw InputError("sampler: mixed sampling needs a share per source (mix: {name: share})");
    std::vector<double> shares;
    for (const auto& [src, w] : mix_shares) {
      if (!(w > 0) || !std::isfinite(w))
        throw InputError("sampler: the share of source '" + src + "' must be a positive number");
      shares.push_back(w);
    }
    const std::vector<int64_t> quota = apportion(groups, shares);
    size_t k = 0;
    for (const auto& [src, w] : mix_shares) {
      std::vector<size_t> rows;
      for (size_t i = 0; i < m.rows.size(); ++i)
        if (m.rows[i].source == src) rows.push_back(i);
      if (rows.empty())
        throw InputError("sampler: no row of the manifest has source '" + src +
                         "' (auface data merge writes each row's source: the input manifest's file stem)");
      if (quota[k] > 0)
        pools_.push_back(Pool{"rows of source '" + src + "'", units_of(m, rows, group_), quota[k], mix(seed, 1 + k)});
      ++k;
    }
  }
  for (const Pool& p : pools_)
    if (int64_t(p.units.size()) < p.quota)
      throw InputError("sampler: " + std::to_string(p.units.size()) +
                       (group_ > 1 ? " subjects with >= " + std::to_string(group_) + " images among the " : " ") +
                       p.name + "; a batch needs " + std::to_string(p.quota));
}

int64_t Sampler::batches_per_epoch() const {
  int64_t most = 1;
  for (const Pool& p : pools_) most = std::max(most, int64_t(p.units.size()) / p.quota);
  return most;
}

std::vector<size_t> Sampler::batch(int64_t index) const {
  std::vector<size_t> out;
  for (const Pool& p : pools_) {
    const int64_t per = int64_t(p.units.size()) / p.quota, epoch = index / per, in = index % per;
    const auto order = permutation(p.units.size(), mix(p.seed, uint64_t(epoch)));
    for (int64_t g = 0; g < p.quota; ++g) {
      const size_t u = order[size_t(in * p.quota + g)];
      if (group_ <= 1) {
        out.push_back(p.units[u][0]);
        continue;
      }
      const auto pick = permutation(p.units[u].size(), mix(mix(p.seed, uint64_t(epoch)), u + 1));
      for (int64_t k = 0; k < group_; ++k) out.push_back(p.units[u][pick[size_t(k)]]);
    }
  }
  return out;
}

std::vector<float> ground_truth_shape(const std::string& params_file, const model::FaceModel& m, int64_t size) {
  std::ifstream in(params_file);
  if (!in) throw InputError("cannot read the parameters file '" + params_file + "'");
  render::FaceParams p;
  try {
    p = render::params_from_json(nlohmann::json::parse(in), m, size);
  } catch (const nlohmann::json::exception& e) {
    throw InputError("parameters file '" + params_file + "' is not valid JSON: " + e.what());
  }
  std::vector<float> out = p.beta;
  out.insert(out.end(), p.alpha.begin(), p.alpha.end());
  return out;
}

Batch load_batch(const Manifest& m, const std::vector<size_t>& rows, const model::FaceModel& fm, const LoadOptions& o,
                 std::vector<std::string>* skipped) {
  frontend::PrepareOptions po;
  po.size = o.size;
  po.align = o.align;
  po.skin_mask = o.skin_mask;
  const size_t n = rows.size();
  std::vector<frontend::PreparedFace> faces(n);
  std::vector<std::vector<float>> labels(n), shapes(n);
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
      if (!s.params.empty()) shapes[i] = ground_truth_shape(s.params, fm, o.size);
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
  for (size_t i = 0; i < n; ++i)
    if (failures[i]) std::rethrow_exception(failures[i]);
  // Each unreadable row takes the next readable row of its group (in order, wrapping).
  std::vector<size_t> use(n);
  const size_t g = o.group > 1 && n % size_t(o.group) == 0 ? size_t(o.group) : n;
  for (size_t i = 0; i < n; ++i) {
    use[i] = i;
    if (errors[i].empty()) continue;
    if (!skipped) throw InputError(errors[i]);
    skipped->push_back(errors[i]);
    const size_t g0 = i / g * g;
    size_t k = 1;
    while (k < g && !errors[g0 + (i - g0 + k) % g].empty()) ++k;
    if (k == g)
      throw InputError("no readable image in a group of " + std::to_string(g) + " rows of " + m.path + " (" +
                       errors[i] + ")");
    use[i] = g0 + (i - g0 + k) % g;
  }
  // Replacements copy their source row first; every readable row is then moved into place.
  Batch b;
  b.images.resize(n), b.landmarks.resize(n), b.masks.resize(n), b.au_labels.resize(n), b.shapes.resize(n);
  for (size_t i = 0; i < n; ++i)
    if (use[i] != i) {
      b.images[i] = faces[use[i]].crop;
      b.landmarks[i] = faces[use[i]].landmarks;
      b.masks[i] = faces[use[i]].mask;
      b.au_labels[i] = labels[use[i]];
      b.shapes[i] = shapes[use[i]];
    }
  for (size_t i = 0; i < n; ++i)
    if (use[i] == i) {
      b.images[i] = std::move(faces[i].crop);
      b.landmarks[i] = std::move(faces[i].landmarks);
      b.masks[i] = std::move(faces[i].mask);
      b.au_labels[i] = std::move(labels[i]);
      b.shapes[i] = std::move(shapes[i]);
    }
  return b;
}

}  // namespace auface::data
