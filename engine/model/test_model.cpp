// The procedural test model: A TEST FIXTURE for fast unit tests on lavapipe, not a face
// model. A 25 x 21 grid bent into a face-sized dome (centimetres, the axes of FaceModel),
// 68 landmarks placed on a schematic face layout, 3 smooth identity modes and 13 local
// expression shapes named like ICT-FaceKit's, so the AU table, masks and albedo are built
// by the same code as for a real model.
#include <cmath>

#include "model/import.h"

namespace auface::model {

namespace {

constexpr int kNx = 25, kNy = 21;
constexpr double kPi = 3.14159265358979323846;

double dome_z(double x, double y) {
  const double r = 1.0 - (x / 8.0) * (x / 8.0) - (y / 10.5) * (y / 10.5);
  const double nose = 2.5 * std::exp(-(x * x) / (2 * 0.8 * 0.8) - (y * y) / (2 * 2.0 * 2.0));
  return 10.0 * std::sqrt(std::max(0.05, r)) + nose;
}

void schematic_landmarks(double out[68][2]) {
  int i = 0;
  for (int k = 0; k < 17; ++k, ++i) {  // jaw
    const double t = k / 16.0;
    out[i][0] = -7.0 * std::cos(kPi * t);
    out[i][1] = 3.0 - 11.5 * std::sin(kPi * t);
  }
  for (int side = 0; side < 2; ++side)  // brows: 17-21 (image left), 22-26
    for (int k = 0; k < 5; ++k, ++i) {
      const double u = k / 4.0;
      out[i][0] = side == 0 ? -6.0 + 4.5 * u : 1.5 + 4.5 * u;
      out[i][1] = 5.0 + 0.7 * std::sin(kPi * u);
    }
  for (int k = 0; k < 4; ++k, ++i) {  // nose bridge 27-30
    out[i][0] = 0.0;
    out[i][1] = 3.5 - 1.03 * k;
  }
  for (int k = 0; k < 5; ++k, ++i) {  // nostrils 31-35
    out[i][0] = -1.5 + 0.75 * k;
    out[i][1] = -1.0;
  }
  for (double cx : {-3.3, 3.3})  // eyes 36-41, 42-47: corner, upper, upper, corner, lower, lower
    for (int k = 0; k < 6; ++k, ++i) {
      const double a = kPi - k * kPi / 3.0;
      out[i][0] = cx + 1.2 * std::cos(a);
      out[i][1] = 3.2 + 0.45 * std::sin(a);
    }
  for (int k = 0; k < 12; ++k, ++i) {  // outer lips 48-59
    const double a = kPi - k * kPi / 6.0;
    out[i][0] = 2.5 * std::cos(a);
    out[i][1] = -3.5 + 1.0 * std::sin(a);
  }
  for (int k = 0; k < 8; ++k, ++i) {  // inner lips 60-67
    const double a = kPi - k * kPi / 4.0;
    out[i][0] = 1.6 * std::cos(a);
    out[i][1] = -3.5 + 0.35 * std::sin(a);
  }
}

struct Bump {
  const char* name;
  double cx, cy, radius, dx, dy, dz;
};

}  // namespace

FaceModel make_test_model() {
  FaceModel m;
  m.name = "auface procedural test model (a test fixture, not a face model)";
  m.source = "auface make_test_model(): deterministic procedural geometry";
  m.license = "part of auface";
  m.units = "cm";
  m.vertices = kNx * kNy;
  for (int j = 0; j < kNy; ++j)
    for (int i = 0; i < kNx; ++i) {
      const double x = -7.0 + 14.0 * i / (kNx - 1), y = -9.0 + 18.0 * j / (kNy - 1);
      m.mean.insert(m.mean.end(), {float(x), float(y), float(dome_z(x, y))});
    }
  for (int j = 0; j + 1 < kNy; ++j)
    for (int i = 0; i + 1 < kNx; ++i) {
      const uint32_t a = j * kNx + i, b = a + 1, c = a + kNx + 1, d = a + kNx;
      m.triangles.insert(m.triangles.end(), {a, b, c, a, c, d});  // counter-clockwise seen from +z
    }
  double lm[68][2];
  schematic_landmarks(lm);
  for (auto& p : lm) {
    uint32_t best = 0;
    double best_d = 1e30;
    for (uint32_t v = 0; v < m.vertices; ++v) {
      const double dx = m.mean[3 * v] - p[0], dy = m.mean[3 * v + 1] - p[1], d = dx * dx + dy * dy;
      if (d < best_d) best_d = d, best = v;
    }
    m.landmarks.push_back(best);
  }
  for (uint32_t v = 0; v < m.vertices; ++v) {
    m.face_region.push_back(v);
    m.source_vertex.push_back(v);
  }
  // Identity (one "standard deviation" each): a wider jaw, a fuller brow ridge, a longer nose.
  // Local shape changes, not global scalings, which a camera scale would mimic exactly.
  for (int mode = 0; mode < 3; ++mode) {
    for (int64_t v = 0; v < m.vertices; ++v) {
      const double x = m.mean[3 * v], y = m.mean[3 * v + 1];
      const double nose = std::exp(-(x * x) / (2 * 0.8 * 0.8) - (y * y) / (2 * 2.0 * 2.0));
      const double jaw = std::exp(-((y + 6.0) * (y + 6.0)) / (2 * 2.0 * 2.0));
      const double brow = std::exp(-(x * x) / (2 * 3.0 * 3.0) - ((y - 5.0) * (y - 5.0)) / (2 * 1.2 * 1.2));
      const double d[3] = {mode == 0 ? 0.1 * x * jaw : 0.0, 0.0,
                           mode == 1 ? 0.6 * brow : (mode == 2 ? 0.8 * nose : 0.0)};
      for (double c : d) m.id_basis.push_back(float(c));
    }
    m.id_sigma.push_back(1.0f);
  }
  const Bump bumps[] = {
      {"browDown_L", 3.0, 5.0, 1.2, 0.0, -0.5, 0.1},      {"browDown_R", -3.0, 5.0, 1.2, 0.0, -0.5, 0.1},
      {"browInnerUp_L", 1.5, 5.2, 1.0, 0.0, 0.6, 0.0},    {"browInnerUp_R", -1.5, 5.2, 1.0, 0.0, 0.6, 0.0},
      {"browOuterUp_L", 5.0, 5.2, 1.0, 0.0, 0.6, 0.0},    {"browOuterUp_R", -5.0, 5.2, 1.0, 0.0, 0.6, 0.0},
      {"eyeBlink_L", 3.3, 3.4, 0.6, 0.0, -0.4, 0.0},      {"eyeBlink_R", -3.3, 3.4, 0.6, 0.0, -0.4, 0.0},
      {"jawOpen", 0.0, -7.0, 3.0, 0.0, -1.2, -0.2},       {"mouthFrown_L", 2.5, -3.5, 0.9, 0.1, -0.5, 0.0},
      {"mouthFrown_R", -2.5, -3.5, 0.9, -0.1, -0.5, 0.0}, {"mouthSmile_L", 2.5, -3.5, 0.9, 0.4, 0.6, -0.3},
      {"mouthSmile_R", -2.5, -3.5, 0.9, -0.4, 0.6, -0.3},
  };
  for (const Bump& b : bumps) {
    m.exp_names.push_back(b.name);
    for (int64_t v = 0; v < m.vertices; ++v) {
      const double x = m.mean[3 * v] - b.cx, y = m.mean[3 * v + 1] - b.cy;
      const double w = std::exp(-(x * x + y * y) / (2 * b.radius * b.radius));
      m.exp_basis.insert(m.exp_basis.end(), {float(w * b.dx), float(w * b.dy), float(w * b.dz)});
    }
  }
  MaskOptions masks;
  masks.sigma = 1.0f;  // the test mesh is coarse (0.6-0.9 cm edges)
  build_au_model(m, {1, 2, 4, 12, 15, 27, 45}, masks);
  AlbedoOptions albedo;
  albedo.eigenvectors = 4;
  build_albedo(m, albedo);
  m.notes = "test fixture; AUs from the ICT table on ICT-named procedural shapes";
  m.validate("test model");
  return m;
}

}  // namespace auface::model
