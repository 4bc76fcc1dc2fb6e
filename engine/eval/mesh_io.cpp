#include "eval/mesh_io.h"

#include <Inventor/SoDB.h>
#include <Inventor/SoInput.h>
#include <Inventor/VRMLnodes/SoVRMLCoordinate.h>
#include <Inventor/VRMLnodes/SoVRMLIndexedFaceSet.h>
#include <Inventor/actions/SoCallbackAction.h>
#include <Inventor/errors/SoReadError.h>
#include <Inventor/nodes/SoSeparator.h>

#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/TriangleMeshIO.h>
#include <open3d/utility/Logging.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "error.h"
#include "io/atomic_file.h"
#include "model/obj.h"

namespace auface::eval {

namespace {

std::string lower_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

void check_finite(const Mesh& m, const std::string& path) {
  for (size_t i = 0; i < m.v.size(); ++i)
    if (!std::isfinite(m.v[i]))
      throw InputError("'" + path + "': vertex " + std::to_string(i / 3) + " has a non-finite coordinate");
}

Mesh from_obj(const std::string& path) {
  const model::ObjMesh o = model::read_obj(path, true);
  Mesh m;
  m.v.assign(o.positions.begin(), o.positions.end());
  for (int64_t f = 0; f < o.face_count(); ++f) {
    const uint32_t b = o.face_offsets[size_t(f)], e = o.face_offsets[size_t(f) + 1];
    for (uint32_t k = b + 1; k + 1 < e; ++k)
      m.f.insert(m.f.end(), {o.face_indices[b], o.face_indices[k], o.face_indices[k + 1]});
  }
  return m;
}

Mesh from_ply(const std::string& path) {
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  open3d::geometry::TriangleMesh t;
  if (!std::ifstream(path)) throw InputError("cannot open '" + path + "': no such file or not readable");
  if (!open3d::io::ReadTriangleMesh(path, t) || t.vertices_.empty())
    throw InputError("'" + path + "' is not a readable PLY mesh (Open3D could not parse it or it has no vertices)");
  Mesh m;
  m.v.reserve(t.vertices_.size() * 3);
  for (const auto& p : t.vertices_) m.v.insert(m.v.end(), {p.x(), p.y(), p.z()});
  for (const auto& f : t.triangles_) {
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || size_t(f[k]) >= t.vertices_.size())
        throw InputError("'" + path + "': a face names vertex " + std::to_string(f[k]) + " of " +
                         std::to_string(t.vertices_.size()));
    m.f.insert(m.f.end(), {uint32_t(f[0]), uint32_t(f[1]), uint32_t(f[2])});
  }
  return m;
}

// VRML97 through Coin3D: every IndexedFaceSet, its points moved by the Transforms above it.
struct VrmlCollect {
  Mesh* m;
  std::string error;
};
std::string* g_read_error = nullptr;

void on_read_error(const SoError* e, void*) {
  if (g_read_error && g_read_error->empty()) *g_read_error = e->getDebugString().getString();
}

SoCallbackAction::Response on_face_set(void* data, SoCallbackAction* action, const SoNode* node) {
  auto* c = static_cast<VrmlCollect*>(data);
  const auto* fs = static_cast<const SoVRMLIndexedFaceSet*>(node);
  const SoNode* cn = fs->coord.getValue();
  if (!cn || !cn->isOfType(SoVRMLCoordinate::getClassTypeId())) return SoCallbackAction::CONTINUE;
  const auto* coord = static_cast<const SoVRMLCoordinate*>(cn);
  const SbMatrix& mm = action->getModelMatrix();
  const uint32_t base = uint32_t(c->m->v.size() / 3);
  const int n = coord->point.getNum();
  const SbVec3f* pts = coord->point.getValues(0);
  for (int i = 0; i < n; ++i) {
    SbVec3f q;
    mm.multVecMatrix(pts[i], q);
    c->m->v.insert(c->m->v.end(), {double(q[0]), double(q[1]), double(q[2])});
  }
  const int ni = fs->coordIndex.getNum();
  const int32_t* idx = fs->coordIndex.getValues(0);
  std::vector<uint32_t> poly;
  auto flush = [&] {
    for (size_t k = 1; k + 1 < poly.size(); ++k) c->m->f.insert(c->m->f.end(), {poly[0], poly[k], poly[k + 1]});
    poly.clear();
  };
  for (int i = 0; i < ni; ++i) {
    if (idx[i] < 0) {
      flush();
      continue;
    }
    if (idx[i] >= n) {
      if (c->error.empty())
        c->error = "an IndexedFaceSet's coordIndex names point " + std::to_string(idx[i]) + " of " + std::to_string(n);
      return SoCallbackAction::ABORT;
    }
    poly.push_back(base + uint32_t(idx[i]));
  }
  flush();
  return SoCallbackAction::CONTINUE;
}

Mesh from_vrml(const std::string& path) {
  static const bool initialised = [] {
    SoDB::init();
    return true;
  }();
  (void)initialised;
  if (!std::ifstream(path)) throw InputError("cannot open '" + path + "': no such file or not readable");
  std::string read_error;
  g_read_error = &read_error;
  SoReadError::setHandlerCallback(on_read_error, nullptr);
  SoInput in;
  SoSeparator* root = in.openFile(path.c_str()) ? SoDB::readAll(&in) : nullptr;
  g_read_error = nullptr;
  if (!root)
    throw InputError("'" + path + "' is not a readable VRML97 file" + (read_error.empty() ? "" : ": " + read_error));
  root->ref();
  Mesh m;
  VrmlCollect c{&m, {}};
  SoCallbackAction ca;
  ca.addPreCallback(SoVRMLIndexedFaceSet::getClassTypeId(), on_face_set, &c);
  ca.apply(root);
  root->unref();
  if (!c.error.empty()) throw InputError("'" + path + "': " + c.error);
  if (m.v.empty()) throw InputError("'" + path + "' has no IndexedFaceSet with Coordinate points (VRML97 expected)");
  return m;
}

}  // namespace

Mesh read_mesh(const std::string& path) {
  const std::string e = lower_extension(path);
  Mesh m;
  if (e == ".obj")
    m = from_obj(path);
  else if (e == ".ply")
    m = from_ply(path);
  else if (e == ".wrl" || e == ".vrml")
    m = from_vrml(path);
  else
    throw InputError("'" + path + "': unknown mesh format '" + e + "' (use .obj, .ply, or VRML97 .wrl)");
  if (m.v.empty()) throw InputError("'" + path + "' has no vertices");
  check_finite(m, path);
  return m;
}

std::vector<double> read_landmarks_3d(const std::string& path, int count) {
  const std::string text = io::read_text_file(path, io::kMaxSmallText, "landmark file");
  std::vector<double> p;
  const std::string e = lower_extension(path);
  auto number = [&](const std::string& s, const std::string& where) {
    size_t used = 0;
    double x = 0;
    try {
      x = std::stod(s, &used);
    } catch (const std::exception&) { used = 0; }
    if (used == 0 || used != s.size() || !std::isfinite(x))
      throw InputError("'" + path + "' " + where + ": '" + s + "' is not a finite number");
    return x;
  };
  if (e == ".pp") {
    // <point ... x="1" y="2" z="3" .../> elements in file order (MeshLab's picked points).
    int k = 0;
    for (size_t at = text.find("<point"); at != std::string::npos; at = text.find("<point", at + 6), ++k) {
      const size_t close = text.find('>', at);
      if (close == std::string::npos)
        throw InputError("'" + path + "' point " + std::to_string(k) + " is not closed ('>')");
      const std::string attrs = text.substr(at + 6, close - at - 6);
      for (const char axis : {'x', 'y', 'z'}) {
        size_t pos = std::string::npos;
        for (size_t i = 0; i + 1 < attrs.size(); ++i)
          if (attrs[i] == axis && (i == 0 || std::isspace(static_cast<unsigned char>(attrs[i - 1])))) {
            size_t j = i + 1;
            while (j < attrs.size() && std::isspace(static_cast<unsigned char>(attrs[j]))) ++j;
            if (j < attrs.size() && attrs[j] == '=') {
              ++j;
              while (j < attrs.size() && std::isspace(static_cast<unsigned char>(attrs[j]))) ++j;
              if (j < attrs.size() && attrs[j] == '"') {
                pos = j + 1;
                break;
              }
            }
          }
        const size_t end = pos == std::string::npos ? pos : attrs.find('"', pos);
        if (end == std::string::npos)
          throw InputError("'" + path + "' point " + std::to_string(k) + " has no " + axis + "=\"...\" attribute");
        p.push_back(number(attrs.substr(pos, end - pos), "point " + std::to_string(k)));
      }
    }
  } else {
    std::string line;
    std::istringstream ls(text);
    int lineno = 0;
    while (std::getline(ls, line)) {
      ++lineno;
      std::replace(line.begin(), line.end(), ',', ' ');
      std::istringstream cs(line);
      std::vector<std::string> cells;
      for (std::string c; cs >> c;) cells.push_back(c);
      if (cells.empty() || cells[0][0] == '#') continue;
      if (cells.size() != 3)
        throw InputError("'" + path + "' line " + std::to_string(lineno) + ": expected three numbers 'x y z'");
      for (const auto& c : cells) p.push_back(number(c, "line " + std::to_string(lineno)));
    }
  }
  if (int(p.size() / 3) != count)
    throw InputError("'" + path + "' has " + std::to_string(p.size() / 3) + " landmarks; expected " +
                     std::to_string(count) + " (NoW's 7: outer and inner eye corners, nose bottom, mouth corners)");
  return p;
}

std::vector<double> vertex_landmarks(const Mesh& m, const std::vector<uint32_t>& vertices, const std::string& what) {
  std::vector<double> p;
  for (uint32_t i : vertices) {
    if (int64_t(i) >= m.vertex_count())
      throw InputError(what + ": landmark vertex " + std::to_string(i) + " is outside the mesh's " +
                       std::to_string(m.vertex_count()) + " vertices (is the mesh in the model's topology?)");
    p.insert(p.end(), {m.v[i * 3], m.v[i * 3 + 1], m.v[i * 3 + 2]});
  }
  return p;
}

}  // namespace auface::eval
