#include "model/face_model.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "error.h"
#include "io/atomic_file.h"
#include "model/h5.h"

namespace auface::model {

int FaceModel::au_index(int facs) const {
  for (size_t k = 0; k < au_ids.size(); ++k)
    if (au_ids[k] == facs) return static_cast<int>(k);
  return -1;
}

namespace {

struct Checker {
  const std::string& what;
  [[noreturn]] void fail(const std::string& msg) const { throw InputError(what + ": " + msg); }
  void size(const char* name, size_t got, size_t want) const {
    if (got != want)
      fail(std::string(name) + " has " + std::to_string(got) + " values, expected " + std::to_string(want));
  }
  void finite(const char* name, const std::vector<float>& v) const {
    for (size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i]))
        fail(std::string(name) + " holds a non-finite value (NaN or Inf) at " + std::to_string(i));
  }
  void indices(const char* name, const std::vector<uint32_t>& v, int64_t limit) const {
    for (size_t i = 0; i < v.size(); ++i)
      if (v[i] >= limit)
        fail(std::string(name) + "[" + std::to_string(i) + "] = " + std::to_string(v[i]) + " is not below " +
             std::to_string(limit));
  }
};

}  // namespace

void FaceModel::validate(const std::string& what) const {
  const Checker c{what};
  if (vertices <= 0) c.fail("the model has no vertices");
  const size_t V3 = static_cast<size_t>(vertices) * 3;
  c.size("mean", mean.size(), V3);
  c.size("identity basis", id_basis.size(), id_sigma.size() * V3);
  c.size("expression basis", exp_basis.size(), exp_names.size() * V3);
  if (triangles.empty() || triangles.size() % 3) c.fail("triangle list is empty or not a multiple of 3");
  c.indices("triangles", triangles, vertices);
  c.size("landmarks", landmarks.size(), kLandmarks);
  c.indices("landmarks", landmarks, vertices);
  c.indices("face region", face_region, vertices);
  if (face_region.empty())
    c.fail("the face region (/regions/face) is empty: the photometric loss and the evaluation need its skin vertices");
  if (!source_vertex.empty()) c.size("source vertex map", source_vertex.size(), static_cast<size_t>(vertices));
  const size_t K = au_ids.size(), M = exp_names.size();
  c.size("AU names", au_names.size(), K);
  c.size("AU masks", au_masks.size(), K * vertices);
  c.size("AU templates", au_templates.size(), K * V3);
  c.size("AU template weights", au_template_weights.size(), K * M);
  if (K) c.size("template neutral", template_neutral.size(), V3);
  for (size_t i = 0; i < au_masks.size(); ++i)
    if (!(au_masks[i] >= 0.0f && au_masks[i] <= 1.0f))
      c.fail("AU mask value " + std::to_string(au_masks[i]) + " of AU" + std::to_string(au_ids[i / vertices]) +
             " is outside [0, 1]");
  c.size("albedo mean", albedo_mean.size(), V3);
  if (albedo_basis.size() % V3) c.fail("albedo basis size is not a multiple of V x 3");
  for (float s : id_sigma)
    if (!(s > 0.0f) || !std::isfinite(s)) c.fail("identity mode scales must be positive and finite");
  c.finite("mean", mean);
  c.finite("identity basis", id_basis);
  c.finite("expression basis", exp_basis);
  c.finite("AU templates", au_templates);
  c.finite("AU template weights", au_template_weights);
  if (!std::isfinite(mask_threshold) || !std::isfinite(mask_sigma))
    c.fail("the AU mask threshold and sigma must be finite");
  c.finite("template neutral", template_neutral);
  c.finite("albedo mean", albedo_mean);
  c.finite("albedo basis", albedo_basis);
}

double mm_per_unit(const FaceModel& m) {
  if (m.units == "mm") return 1.0;
  if (m.units == "m") return 1000.0;
  return 10.0;
}

nlohmann::json model_info(const FaceModel& m) {
  return nlohmann::json{
      {"name", m.name},
      {"format_version", kFormatVersion},
      {"vertices", m.vertices},
      {"triangles", m.triangle_count()},
      {"identity_modes", m.identity_modes()},
      {"expression_shapes", m.expression_shapes()},
      {"expression_names", m.exp_names},
      {"landmarks", m.landmarks.size()},
      {"face_region_vertices", m.face_region.size()},
      {"aus", m.au_ids},
      {"au_names", m.au_names},
      {"mask_threshold", m.mask_threshold},
      {"mask_sigma", m.mask_sigma},
      {"albedo", {{"kind", m.albedo_kind}, {"modes", m.albedo_modes()}}},
      {"units", m.units},
      {"axes", m.axes},
      {"source", m.source},
      {"license", m.license},
      {"notes", m.notes},
  };
}

// ---- HDF5 layout (docs/face-model.md) ----

void save_model(const FaceModel& m, const std::string& path) {
  m.validate("model to save as '" + path + "'");
  namespace fs = std::filesystem;
  const std::string tmp = io::temp_path_for(path);
  try {
    h5::File f = h5::File::create(tmp);
    const uint64_t V = static_cast<uint64_t>(m.vertices), N = m.id_sigma.size(), M = m.exp_names.size(),
                   K = m.au_ids.size(), T = m.triangles.size() / 3, A = m.albedo_basis.size() / (V * 3);
    f.write_f32("/shape/mean", m.mean, {V, 3});
    f.write_f32("/shape/identity/basis", m.id_basis, {N, V, 3});
    f.write_f32("/shape/identity/sigma", m.id_sigma, {N});
    f.write_f32("/shape/expression/basis", m.exp_basis, {M, V, 3});
    f.write_strings("/shape/expression/names", m.exp_names);
    f.write_u32("/topology/triangles", m.triangles, {T, 3});
    if (!m.source_vertex.empty()) f.write_u32("/topology/source_vertex", m.source_vertex, {V});
    f.write_u32("/landmarks/ibug68", m.landmarks, {m.landmarks.size()});
    std::vector<uint32_t> now7;
    for (int i : kNow7) now7.push_back(m.landmarks[i]);
    f.write_u32("/landmarks/now7", now7, {7});
    f.write_u32("/regions/face", m.face_region, {m.face_region.size()});
    f.write_i32("/au/ids", m.au_ids, {K});
    f.write_strings("/au/names", m.au_names);
    f.write_f32("/au/masks", m.au_masks, {K, V});
    f.write_f32("/au/templates", m.au_templates, {K, V, 3});
    f.write_f32("/au/template_weights", m.au_template_weights, {K, M});
    f.write_f32("/au/template_neutral", m.template_neutral.empty() ? m.mean : m.template_neutral, {V, 3});
    f.set_attr("/au", "mask_threshold", m.mask_threshold);
    f.set_attr("/au", "mask_sigma", m.mask_sigma);
    f.write_f32("/albedo/mean", m.albedo_mean, {V, 3});
    f.write_f32("/albedo/basis", m.albedo_basis, {A, V, 3});
    f.set_attr("/albedo", "kind", m.albedo_kind);
    f.set_attr("/", "format", std::string("auface-face-model"));
    f.set_attr("/", "format_version", static_cast<double>(kFormatVersion));
    f.set_attr("/", "name", m.name);
    f.set_attr("/", "units", m.units);
    f.set_attr("/", "axes", m.axes);
    f.set_attr("/", "source", m.source);
    f.set_attr("/", "license", m.license);
    f.set_attr("/", "notes", m.notes);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  io::replace_file(tmp, path);
}

FaceModel load_model(const std::string& path) {
  h5::File f = h5::File::open(path);
  if (f.attr_string("/", "format", "") != "auface-face-model")
    throw InputError("'" + path +
                     "' is an HDF5 file but not an auface face model (no format='auface-face-model' "
                     "attribute); import a model with 'auface model import-ict' or 'import-bfm'");
  const double vnum = f.attr_number("/", "format_version", 0);
  if (!std::isfinite(vnum) || vnum != std::floor(vnum) || std::abs(vnum) > 1e6)
    throw InputError("'" + path + "' has a corrupt format_version attribute (not a whole number): re-import the model");
  const int version = static_cast<int>(vnum);
  if (version != kFormatVersion)
    throw InputError("'" + path + "' is face-model format version " + std::to_string(version) +
                     "; this auface reads version " + std::to_string(kFormatVersion) + ": re-import the model");
  FaceModel m;
  m.name = f.attr_string("/", "name", "");
  m.units = f.attr_string("/", "units", "");
  m.axes = f.attr_string("/", "axes", "");
  m.source = f.attr_string("/", "source", "");
  m.license = f.attr_string("/", "license", "");
  m.notes = f.attr_string("/", "notes", "");
  h5::Dims d;
  m.mean = f.read_f32("/shape/mean", &d);
  if (d.size() != 2 || d[1] != 3) throw InputError("'" + path + "': /shape/mean must be [V, 3]");
  m.vertices = static_cast<int64_t>(d[0]);
  m.id_basis = f.read_f32("/shape/identity/basis");
  m.id_sigma = f.read_f32("/shape/identity/sigma");
  m.exp_basis = f.read_f32("/shape/expression/basis");
  m.exp_names = f.read_strings("/shape/expression/names");
  m.triangles = f.read_u32("/topology/triangles");
  if (f.exists("/topology/source_vertex")) m.source_vertex = f.read_u32("/topology/source_vertex");
  m.landmarks = f.read_u32("/landmarks/ibug68");
  m.face_region = f.read_u32("/regions/face");
  m.au_ids = f.read_i32("/au/ids");
  m.au_names = f.read_strings("/au/names");
  m.au_masks = f.read_f32("/au/masks");
  m.au_templates = f.read_f32("/au/templates");
  m.au_template_weights = f.read_f32("/au/template_weights");
  m.template_neutral = f.read_f32("/au/template_neutral");
  m.mask_threshold = static_cast<float>(f.attr_number("/au", "mask_threshold", 0));
  m.mask_sigma = static_cast<float>(f.attr_number("/au", "mask_sigma", 0));
  m.albedo_kind = f.attr_string("/albedo", "kind", "");
  m.albedo_mean = f.read_f32("/albedo/mean");
  m.albedo_basis = f.read_f32("/albedo/basis");
  m.validate("'" + path + "'");
  return m;
}

}  // namespace auface::model
