// ICT-FaceKit import: OBJ meshes + vertex_indices.json, as the authors publish them.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "error.h"
#include "io/atomic_file.h"
#include "model/import.h"
#include "model/obj.h"

namespace auface::model {

namespace fs = std::filesystem;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Reads many OBJ files (vertex positions only) on all cores.
std::vector<ObjMesh> read_all(const std::vector<fs::path>& files) {
  std::vector<ObjMesh> out(files.size());
  std::vector<std::exception_ptr> errors(files.size());
  const unsigned workers = std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(), 8));
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      for (size_t i = w; i < files.size(); i += workers) {
        try {
          out[i] = read_obj(files[i].string(), false);
        } catch (...) { errors[i] = std::current_exception(); }
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

}  // namespace

FaceModel import_ict(const std::string& dir_arg, const IctOptions& o) {
  fs::path dir(dir_arg);
  if (io::is_folder(dir / "FaceXModel")) dir /= "FaceXModel";
  if (!io::is_folder(dir))
    throw InputError("'" + dir_arg + "' is not a folder: give the ICT-FaceKit folder (or its FaceXModel folder)");
  int64_t V = 0;
  if (o.region == "narrow")
    V = 6706;
  else if (o.region == "full")
    V = 9409;
  else
    throw InputError("--region must be 'narrow' or 'full' (got '" + o.region + "')");

  const fs::path index_file = dir / "vertex_indices.json";
  if (!io::path_exists(index_file))
    throw InputError("'" + index_file.string() + "' is missing: is '" + dir_arg + "' ICT-FaceKit's FaceXModel folder?");
  nlohmann::json idx;
  try {
    idx = nlohmann::json::parse(read_text(index_file));
  } catch (const std::exception& e) {
    throw InputError("'" + index_file.string() + "' is not valid JSON: " + e.what());
  }
  if (!idx.contains("expressions") || !idx.contains("idx_to_landmark_verts"))
    throw InputError("'" + index_file.string() + "' lacks 'expressions' or 'idx_to_landmark_verts'");
  const auto names = idx["expressions"].get<std::vector<std::string>>();
  const auto landmarks = idx["idx_to_landmark_verts"].get<std::vector<uint32_t>>();
  if (landmarks.size() != kLandmarks)
    throw InputError("'" + index_file.string() + "': idx_to_landmark_verts has " + std::to_string(landmarks.size()) +
                     " entries, expected 68");
  if (o.identity_modes < 0 || o.identity_modes > 100) throw InputError("ICT has 0 to 100 identity modes");

  const ObjMesh neutral = read_obj((dir / "generic_neutral_mesh.obj").string(), true);
  if (neutral.vertex_count() < V)
    throw InputError("'" + (dir / "generic_neutral_mesh.obj").string() + "' has " +
                     std::to_string(neutral.vertex_count()) + " vertices; ICT's has 26719");

  std::vector<fs::path> files;
  for (int i = 0; i < o.identity_modes; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "identity%03d.obj", i);
    files.push_back(dir / name);
  }
  for (auto& n : names) files.push_back(dir / (n + ".obj"));
  for (auto& f : files)
    if (!io::path_exists(f)) throw InputError("'" + f.string() + "' is missing from the ICT-FaceKit folder");
  const std::vector<ObjMesh> meshes = read_all(files);

  FaceModel m;
  m.name = "ICT-FaceKit light (" + o.region + " face area)";
  m.units = "cm";
  m.vertices = V;
  m.mean.assign(neutral.positions.begin(), neutral.positions.begin() + V * 3);
  auto displacement = [&](const ObjMesh& mesh, const fs::path& file, std::vector<float>& out) {
    if (mesh.vertex_count() != neutral.vertex_count())
      throw InputError("'" + file.string() + "' has " + std::to_string(mesh.vertex_count()) +
                       " vertices, the neutral mesh " + std::to_string(neutral.vertex_count()));
    for (int64_t i = 0; i < V * 3; ++i) out.push_back(mesh.positions[i] - neutral.positions[i]);
  };
  for (int i = 0; i < o.identity_modes; ++i) {
    displacement(meshes[i], files[i], m.id_basis);
    m.id_sigma.push_back(1.0f);  // ICT's modes are one standard deviation (sample weights from N(0, 1))
  }
  for (size_t e = 0; e < names.size(); ++e)
    displacement(meshes[o.identity_modes + e], files[o.identity_modes + e], m.exp_basis);
  m.exp_names = names;

  // Polygons entirely inside the region, split into triangles as fans (a, b, c), (a, c, d):
  // ICT's quads keep their winding, counter-clockwise seen from outside.
  for (int64_t f = 0; f < neutral.face_count(); ++f) {
    const uint32_t b = neutral.face_offsets[f], e = neutral.face_offsets[f + 1];
    bool inside = true;
    for (uint32_t k = b; k < e; ++k) inside = inside && neutral.face_indices[k] < V;
    if (!inside) continue;
    for (uint32_t k = b + 1; k + 1 < e; ++k) {
      m.triangles.push_back(neutral.face_indices[b]);
      m.triangles.push_back(neutral.face_indices[k]);
      m.triangles.push_back(neutral.face_indices[k + 1]);
    }
  }
  for (uint32_t l : landmarks)
    if (l >= V)
      throw InputError("ICT landmark vertex " + std::to_string(l) + " is outside the " + o.region + " region");
  m.landmarks = landmarks;
  for (uint32_t v = 0; v < std::min<int64_t>(V, 6706); ++v) m.face_region.push_back(v);  // the narrow face: skin
  for (uint32_t v = 0; v < V; ++v) m.source_vertex.push_back(v);

  build_au_model(m, o.aus, o.masks);
  build_albedo(m, o.albedo);

  m.source = "ICT-FaceKit light, FaceXModel (USC Institute for Creative Technologies), imported by auface from " +
             fs::absolute(dir).string();
  const fs::path license = dir.parent_path() / "LICENSE";
  m.license = io::path_exists(license) ? read_text(license)
                                       : "MIT License, Copyright (c) 2020 USC Institute for Creative Technologies";
  m.notes =
      "AU templates from ICT's FACS table (AU23: auface's combination, see au_model.cpp); masks: core where "
      "|template| >= " +
      std::to_string(o.masks.threshold) + " x max, Gaussian falloff sigma " + std::to_string(o.masks.sigma) +
      " cm along the surface; albedo: " + m.albedo_kind;
  m.validate("ICT import of '" + dir_arg + "'");
  return m;
}

}  // namespace auface::model
