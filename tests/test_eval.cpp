// Scoring: the spatial index against brute force, the NoW / BU-3DFE alignment and distances
// on surfaces with known answers, the mesh and landmark readers, AU tables and F1.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "au/labels.h"
#include "cli_util.h"
#include "error.h"
#include "eval/geometry.h"
#include "eval/surface.h"

namespace fs = std::filesystem;
using namespace auface;

namespace {

fs::path work_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("auface_test_eval_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

// A face-sized height field (mm): an ellipsoidal cap with a nose-like bump and two eye
// dents, so no rigid motion slides it onto itself. n x n vertices over [-60, 60]^2.
eval::Mesh bumpy(int n, double offset = 0) {
  eval::Mesh m;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = -60 + 120.0 * i / (n - 1), y = -60 + 120.0 * j / (n - 1);
      const double z = 40 * std::exp(-(x * x + y * y) / 3000) + 18 * std::exp(-(x * x + (y + 5) * (y + 5)) / 120) -
                       6 * std::exp(-((x - 30) * (x - 30) + (y - 25) * (y - 25)) / 150) -
                       5 * std::exp(-((x + 30) * (x + 30) + (y - 25) * (y - 25)) / 200) + 0.002 * x * y;
      m.v.insert(m.v.end(), {x, y, z + offset});
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = uint32_t(j * n + i), b = a + 1, c = a + uint32_t(n), d = c + 1;
      m.f.insert(m.f.end(), {a, b, d, a, d, c});
    }
  return m;
}

// NoW's 7 landmarks on a height field: outer / inner eye corners, nose bottom, mouth corners.
std::vector<double> landmarks_on(const eval::Mesh& m, int n) {
  const double xy[7][2] = {{-45, 25}, {-15, 25}, {15, 25}, {45, 25}, {0, -10}, {-25, -35}, {25, -35}};
  std::vector<double> l;
  for (const auto& p : xy) {
    const int i = int(std::lround((p[0] + 60) / 120 * (n - 1))), j = int(std::lround((p[1] + 60) / 120 * (n - 1)));
    const double* v = &m.v[size_t(j * n + i) * 3];
    l.insert(l.end(), v, v + 3);
  }
  return l;
}

eval::Similarity some_motion() {
  eval::Similarity a;
  const double ax = 0.3, ay = -0.5, az = 0.2;  // Euler angles
  const double cx = std::cos(ax), sx = std::sin(ax), cy = std::cos(ay), sy = std::sin(ay), cz = std::cos(az),
               sz = std::sin(az);
  a.R = {cy * cz,
         sx * sy * cz - cx * sz,
         cx * sy * cz + sx * sz,
         cy * sz,
         sx * sy * sz + cx * cz,
         cx * sy * sz - sx * cz,
         -sy,
         sx * cy,
         cx * cy};
  a.s = 10;  // e.g. a prediction in cm against a scan in mm
  a.t = {3, -2, 7};
  return a;
}

eval::Mesh moved(const eval::Mesh& m, const eval::Similarity& a) {
  eval::Mesh o = m;
  for (size_t i = 0; i < m.v.size(); i += 3) {
    const auto q = a.apply(&m.v[i]);
    std::copy(q.begin(), q.end(), o.v.begin() + long(i));
  }
  return o;
}

std::vector<double> moved(const std::vector<double>& p, const eval::Similarity& a) {
  eval::Mesh m;
  m.v = p;
  return moved(m, a).v;
}

}  // namespace

TEST(EvalSurface, IndexMatchesBruteForceExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  eval::Mesh m;  // a random triangle soup, including slivers and a degenerate triangle
  for (int i = 0; i < 600; ++i) m.v.insert(m.v.end(), {u(rng), u(rng), 0.3 * u(rng)});
  for (int t = 0; t < 400; ++t)
    m.f.insert(m.f.end(), {uint32_t(rng() % 600), uint32_t(rng() % 600), uint32_t(rng() % 600)});
  m.f.insert(m.f.end(), {5, 5, 5});
  const eval::SurfaceIndex s(m);
  for (int q = 0; q < 2000; ++q) {
    const double p[3] = {1.5 * u(rng), 1.5 * u(rng), u(rng)};
    const eval::Closest a = s.closest(p), b = s.brute_force(p);
    ASSERT_EQ(a.distance, b.distance) << q;
    ASSERT_EQ(a.triangle, b.triangle) << q;
  }
}

TEST(EvalSurface, ClosestPointOnTriangleRegions) {
  const double a[3] = {0, 0, 0}, b[3] = {2, 0, 0}, c[3] = {0, 2, 0};
  auto near = [&](std::array<double, 3> x, std::array<double, 3> e) {
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(x[size_t(d)], e[size_t(d)], 1e-15);
  };
  const double inside[3] = {0.5, 0.5, 3}, vertex[3] = {-1, -1, 0}, edge[3] = {1, -4, 1}, hyp[3] = {3, 3, 0};
  near(eval::closest_on_triangle(inside, a, b, c), {0.5, 0.5, 0});
  near(eval::closest_on_triangle(vertex, a, b, c), {0, 0, 0});
  near(eval::closest_on_triangle(edge, a, b, c), {1, 0, 0});
  near(eval::closest_on_triangle(hyp, a, b, c), {1, 1, 0});
}

TEST(EvalGeometry, MeshAgainstItselfScoresZero) {
  const int n = 61;
  const eval::Mesh m = bumpy(n);
  const auto l = landmarks_on(m, n);
  for (auto protocol : {eval::Protocol::Now, eval::Protocol::Bu3dfe}) {
    eval::ScoreOptions o;
    o.protocol = protocol;
    const eval::ScoreResult r = eval::score(m, l, m, l, o);
    const eval::Summary s = eval::summarise(r.distances_mm);
    EXPECT_GT(s.n, 1000);
    EXPECT_LT(s.n, int64_t(m.v.size() / 3));  // the crop removed the far corners
    EXPECT_LT(s.mean, 1e-9) << eval::protocol_name(protocol);
    EXPECT_LT(r.landmark_rmse_mm, 1e-9);
  }
}

TEST(EvalGeometry, KnownSimilarityIsUndone) {
  // The prediction is the surface in another frame and unit; its landmarks are off by up to
  // 1.5 mm (as a model's landmark vertices are), so the refinement must finish the job.
  const int n = 81;
  const eval::Mesh scan = bumpy(n);
  const auto sl = landmarks_on(scan, n);
  const eval::Similarity a = some_motion();
  eval::Similarity inv;  // scan -> prediction frame
  inv.s = 1 / a.s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) inv.R[size_t(r * 3 + c)] = a.R[size_t(c * 3 + r)];
  inv.t = {0, 0, 0};
  inv.t = inv.apply(a.t.data());
  for (auto& x : inv.t) x = -x;
  const eval::Mesh pred = moved(scan, inv);
  std::vector<double> pl = moved(sl, inv);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-0.15, 0.15);  // prediction units (cm): 1.5 mm
  for (auto& x : pl) x += noise(rng);
  const eval::ScoreResult r = eval::score(pred, pl, scan, sl, {});
  const eval::Summary s = eval::summarise(r.distances_mm);
  EXPECT_LT(s.mean, 1e-5);  // the issue asks for 1e-3 mm
  EXPECT_LT(s.median, 1e-5);
  EXPECT_LT(r.iterations, 30);
  EXPECT_NEAR(r.alignment.s, a.s, 1e-6);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(r.alignment.R[size_t(k)], a.R[size_t(k)], 1e-7);
  const eval::Summary before = eval::summarise([&] {
    eval::ScoreOptions o;
    o.max_iterations = 0;
    return eval::score(pred, pl, scan, sl, o).distances_mm;
  }());
  EXPECT_GT(before.mean, 0.1);  // the landmarks alone leave a visible error
}

TEST(EvalGeometry, NormalOffsetScoresItsDistance) {
  // A plane offset by d: with the alignment fixed at the landmarks' (no refinement, which
  // would slide the offset away), every scan point is d from the surface, in both protocols.
  const int n = 41;
  eval::Mesh plane;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) plane.v.insert(plane.v.end(), {-60 + 3.0 * i, -60 + 3.0 * j, 0.0});
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = uint32_t(j * n + i);
      plane.f.insert(plane.f.end(), {a, a + 1, a + uint32_t(n) + 1, a, a + uint32_t(n) + 1, a + uint32_t(n)});
    }
  const double d = 0.75;
  eval::Mesh scan = plane;
  for (size_t i = 2; i < scan.v.size(); i += 3) scan.v[i] += d;
  const auto l = landmarks_on(plane, n);
  for (auto protocol : {eval::Protocol::Now, eval::Protocol::Bu3dfe}) {
    eval::ScoreOptions o;
    o.protocol = protocol;
    o.max_iterations = 0;
    o.unit_to_mm = 10;  // scan in cm: d cm = 10 d mm
    const eval::ScoreResult r = eval::score(plane, l, scan, l, o);
    for (double e : r.distances_mm) ASSERT_NEAR(e, 10 * d, 1e-9);
  }
}

TEST(EvalGeometry, SummaryAndCumulativeCurve) {
  const eval::Summary s = eval::summarise({4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  const auto c = eval::cumulative_percent({0.5, 1.0, 1.5, 3.0}, 2.0, 0.5);
  ASSERT_EQ(c.size(), 5u);
  EXPECT_DOUBLE_EQ(c[0], 0);
  EXPECT_DOUBLE_EQ(c[1], 25);
  EXPECT_DOUBLE_EQ(c[2], 50);
  EXPECT_DOUBLE_EQ(c[4], 75);
}

TEST(EvalGeometry, CropNeedsLandmarksInTheScanFrame) {
  const int n = 31;
  const eval::Mesh m = bumpy(n);
  auto l = landmarks_on(m, n);
  auto far = l;
  for (size_t i = 0; i < far.size(); i += 3) far[i] += 1000;  // landmarks of another frame
  EXPECT_THROW(eval::score(m, l, m, far, {}), InputError);
  std::vector<double> same(21, 1.0);
  EXPECT_THROW(eval::score(m, same, m, l, {}), InputError);
}

TEST(EvalIo, ReadsObjPlyVrmlAndLandmarks) {
  const fs::path d = work_dir("io");
  write_text(d / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  write_text(
      d / "quad.ply",
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  write_text(d / "quad.wrl",
             "#VRML V2.0 utf8\nTransform { translation 0 0 5 children [ Shape { geometry IndexedFaceSet {\n"
             "  coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0 ] }\n  coordIndex [ 0, 1, 2, 3, -1 ] } } ] }\n");
  for (const char* f : {"quad.obj", "quad.ply", "quad.wrl"}) {
    const eval::Mesh m = eval::read_mesh((d / f).string());
    EXPECT_EQ(m.vertex_count(), 4) << f;
    EXPECT_EQ(m.triangle_count(), 2) << f;
    const double z = std::string(f) == "quad.wrl" ? 5.0 : 0.0;  // the Transform is applied
    EXPECT_EQ(m.v[2], z) << f;
    EXPECT_EQ(m.v[6 + 0], 1.0) << f;
  }
  write_text(d / "bad.wrl",
             "#VRML V2.0 utf8\nTransform { children [ Shape { geometry IndexedFaceSet { coord Coordinate {");
  EXPECT_THROW(eval::read_mesh((d / "bad.wrl").string()), InputError);
  write_text(d / "bad.obj", "v 0 0 nan\n");
  EXPECT_THROW(eval::read_mesh((d / "bad.obj").string()), InputError);
  EXPECT_THROW(eval::read_mesh((d / "missing.ply").string()), InputError);
  EXPECT_THROW(eval::read_mesh((d / "mesh.stl").string()), InputError);

  std::string pp =
      "<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData>\n  <DataFileName name=\"scan.obj\"/>\n "
      "</DocumentData>\n";
  for (int i = 0; i < 7; ++i)
    pp += " <point y=\"" + std::to_string(i) + ".5\" x=\"" + std::to_string(10 * i) +
          "\" active=\"1\" z=\"-1e1\" name=\"" + std::to_string(i) + "\"/>\n";
  write_text(d / "l.pp", pp + "</PickedPoints>\n");
  const auto l = eval::read_landmarks_3d((d / "l.pp").string(), 7);
  ASSERT_EQ(l.size(), 21u);
  EXPECT_EQ(l[3 * 6 + 0], 60.0);
  EXPECT_EQ(l[3 * 6 + 1], 6.5);
  EXPECT_EQ(l[3 * 6 + 2], -10.0);
  write_text(d / "l.txt", "1 2 3\n4,5,6\n7 8 9\n1 1 1\n2 2 2\n3 3 3\n4 4 4\n");
  EXPECT_EQ(eval::read_landmarks_3d((d / "l.txt").string(), 7)[4], 5.0);
  write_text(d / "six.txt", "1 2 3\n4 5 6\n7 8 9\n1 1 1\n2 2 2\n3 3 3\n");
  EXPECT_THROW(eval::read_landmarks_3d((d / "six.txt").string(), 7), InputError);
  write_text(d / "word.txt", "1 2 3\n4 5 six\n");
  EXPECT_THROW(eval::read_landmarks_3d((d / "word.txt").string(), 7), InputError);
}

TEST(EvalAus, HandComputedF1WithUnknowns) {
  const fs::path d = work_dir("aus");
  // auface's aus.csv style: AU01_c, AU12_c (and _r / _p ignored); row c failed (no face).
  write_text(d / "pred.csv",
             "name,face_id,success,AU01_r,AU12_r,AU01_c,AU12_c,AU01_p,AU12_p\n"
             "/x/a.png,0,1,0.1,0.9,0,1,0.2,0.9\n/x/b.png,0,1,0.8,0.9,1,1,0.8,0.9\n/x/c.png,0,0,,,,,,\n"
             "/x/d.png,0,1,0.7,0.1,1,0,0.7,0.1\n/x/e.png,0,1,0.1,0.1,0,0,0.1,0.1\n/x/z.png,0,1,0,0,0,0,0,0\n");
  // BP4D-style labels keyed by file: 9 and empty = not coded.
  write_text(d / "labels.csv",
             "file,AU1,AU12,AU4\na.jpg,1,1,0\nb.jpg,1,0,0\nc.jpg,1,1,0\nd.jpg,9,0,1\ne.jpg,0,,0\nq.jpg,1,1,1\n");
  const au::AuTable p = au::read_au_table((d / "pred.csv").string(), au::Role::Predictions);
  const au::AuTable l = au::read_au_table((d / "labels.csv").string(), au::Role::Labels);
  EXPECT_EQ(p.kind, "occurrence");
  const au::Evaluation e = au::evaluate(p, l, au::Match::Auto);
  EXPECT_EQ(e.match, au::Match::Stem);
  ASSERT_EQ(e.aus, (std::vector<int32_t>{1, 12}));
  EXPECT_EQ(e.matched, 5);                // a b c d e
  EXPECT_EQ(e.unmatched_predictions, 1);  // z
  EXPECT_EQ(e.unmatched_labels, 1);       // q
  EXPECT_EQ(e.no_prediction, 1);          // c
  // AU1 scored on a (pred 0, label 1: FN), b (1, 1: TP), e (0, 0: TN); d uncoded, c no face.
  EXPECT_EQ(e.scores[0].tp, 1);
  EXPECT_EQ(e.scores[0].fn, 1);
  EXPECT_EQ(e.scores[0].tn, 1);
  EXPECT_EQ(e.scores[0].fp, 0);
  EXPECT_DOUBLE_EQ(e.scores[0].f1(), 2.0 / 3.0);
  // AU12 on a (1, 1: TP), b (1, 0: FP), d (0, 0: TN); e empty.
  EXPECT_EQ(e.scores[1].tp, 1);
  EXPECT_EQ(e.scores[1].fp, 1);
  EXPECT_EQ(e.scores[1].tn, 1);
  EXPECT_DOUBLE_EQ(e.scores[1].f1(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(e.mean_f1, 2.0 / 3.0);
  // Only AU1, exact keys: nothing pairs.
  EXPECT_EQ(au::evaluate(p, l, au::Match::Exact, {1}).matched, 0);
  EXPECT_THROW(au::evaluate(p, l, au::Match::Auto, {4}), InputError);  // no AU4 predicted
}

TEST(EvalAus, ProbabilitiesFramesAndBadCells) {
  const fs::path d = work_dir("aus2");
  write_text(d / "pred.csv", "frame, AU01_p, AU02_p\n1, 0.9, 0.2\n2, 0.4, 0.7\n3, 0.6, 0.6\n");
  write_text(d / "labels.csv", "0,1,2,3\n1,1,0,9\n2,0,1,9\n3,0,0,9\n");  // BP4D: column 0 is the frame
  const au::AuTable p = au::read_au_table((d / "pred.csv").string(), au::Role::Predictions, "", 0.5);
  EXPECT_EQ(p.kind, "probability");
  EXPECT_EQ(p.value(1, 1), 1);
  const au::AuTable l = au::read_au_table((d / "labels.csv").string(), au::Role::Labels);
  EXPECT_EQ(l.key_column, "0");
  const au::Evaluation e = au::evaluate(p, l, au::Match::Auto);
  EXPECT_EQ(e.matched, 3);
  EXPECT_EQ(e.aus, (std::vector<int32_t>{1, 2}));
  EXPECT_DOUBLE_EQ(e.scores[0].f1(), 2.0 / 3.0);  // TP 1, FP 1 (frame 3), FN 0
  EXPECT_DOUBLE_EQ(e.scores[1].f1(), 2.0 / 3.0);  // TP 1, FP 1 (frame 3)
  EXPECT_EQ(au::match_key("F001_T1#0012", au::Match::Frame), "12");
  write_text(d / "bad.csv", "frame,AU1\n1,5\n");
  try {
    au::read_au_table((d / "bad.csv").string(), au::Role::Labels);
    FAIL() << "a label of 5 was accepted";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("line 2"), std::string::npos) << x.what();
    EXPECT_NE(std::string(x.what()).find("AU1"), std::string::npos) << x.what();
  }
  write_text(d / "dup.csv", "frame,AU1\n1,1\n01,0\n");
  const au::AuTable dup = au::read_au_table((d / "dup.csv").string(), au::Role::Labels);
  EXPECT_THROW(au::evaluate(p, dup, au::Match::Frame), InputError);
}

TEST(EvalCli, GeometryAndAusCommands) {
  const fs::path d = work_dir("cli");
  const int n = 41;
  const eval::Mesh m = bumpy(n);
  {
    std::ofstream o(d / "scan.obj");
    for (size_t i = 0; i < m.v.size(); i += 3) o << "v " << m.v[i] << " " << m.v[i + 1] << " " << m.v[i + 2] << "\n";
    for (size_t i = 0; i < m.f.size(); i += 3)
      o << "f " << m.f[i] + 1 << " " << m.f[i + 1] + 1 << " " << m.f[i + 2] + 1 << "\n";
    std::ofstream l(d / "scan.txt");
    const auto lm = landmarks_on(m, n);
    for (size_t i = 0; i < lm.size(); i += 3) l << lm[i] << " " << lm[i + 1] << " " << lm[i + 2] << "\n";
  }
  write_text(d / "pairs.csv",
             "name,prediction,scan,scan_landmarks,prediction_landmarks\n"
             "self,scan.obj,scan.obj,scan.txt,scan.txt\nmissing,nope.obj,scan.obj,scan.txt,scan.txt\n");
  const auto r = test::run(test::kAuface + " eval geometry " + (d / "pairs.csv").string() + " --save-aligned -o " +
                           (d / "out").string());
  EXPECT_EQ(r.status, 2) << r.out;  // one pair failed: reported, the rest scored
  std::ifstream in(d / "out" / "geometry.json");
  ASSERT_TRUE(in) << r.out;
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["protocol"], "now");
  EXPECT_EQ(j["images"].size(), 1u);
  EXPECT_EQ(j["failed"].size(), 1u);
  EXPECT_LT(j["overall"]["mean_mm"].get<double>(), 1e-9);
  EXPECT_DOUBLE_EQ(j["cumulative"]["percent"][1].get<double>(), 100.0);
  EXPECT_TRUE(fs::exists(d / "out" / "aligned" / "self.obj"));
  EXPECT_TRUE(fs::exists(d / "out" / "geometry.csv"));

  write_text(d / "pred.csv", "name,face_id,success,AU01_c,AU12_c\na.png,0,1,1,0\nb.png,0,1,1,1\n");
  write_text(d / "lab.csv", "name,AU1,AU12\na,1,1\nb,0,1\n");
  const auto a = test::run(test::kAuface + " eval aus " + (d / "pred.csv").string() + " " + (d / "lab.csv").string() +
                           " --json " + (d / "aus.json").string());
  ASSERT_EQ(a.status, 0) << a.out;
  std::ifstream ai(d / "aus.json");
  const auto aj = nlohmann::json::parse(ai);
  EXPECT_DOUBLE_EQ(aj["per_au"]["1"]["f1"].get<double>(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(aj["per_au"]["12"]["f1"].get<double>(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(aj["mean_f1"].get<double>(), 2.0 / 3.0);
  EXPECT_EQ(aj["per_au"]["12"]["n"], 2);
  const auto bad = test::run(test::kAuface + " eval aus " + (d / "pred.csv").string());
  EXPECT_EQ(bad.status, 2) << bad.out;
  EXPECT_NE(bad.out.find("LABELS"), std::string::npos) << bad.out;
}

TEST(EvalCli, AusFoldsFromAManifest) {
  // Three folds of two labelled images each; the per-fold F1 computed by hand (see comments).
  const fs::path d = work_dir("folds");
  for (int i = 0; i < 6; ++i) write_text(d / ("img" + std::to_string(i) + ".png"), "");
  write_text(d / "m.jsonl",
             "{\"image\": \"img0.png\", \"subject\": \"a\", \"au\": {\"1\": 1, \"12\": 0}, \"fold\": 0}\n"
             "{\"image\": \"img1.png\", \"subject\": \"a\", \"au\": {\"1\": 0, \"12\": 1}, \"fold\": 0}\n"
             "{\"image\": \"img2.png\", \"subject\": \"b\", \"au\": {\"1\": 1, \"12\": 1}, \"fold\": 1}\n"
             "{\"image\": \"img3.png\", \"subject\": \"b\", \"au\": {\"1\": 0, \"12\": 9}, \"fold\": 1}\n"
             "{\"image\": \"img4.png\", \"subject\": \"c\", \"au\": {\"1\": 1}, \"fold\": 2}\n"
             "{\"image\": \"img5.png\", \"subject\": \"c\", \"au\": {\"1\": 0, \"12\": 0}, \"fold\": 2}\n");
  write_text(d / "p.csv",
             "name,face_id,success,AU01_c,AU12_c\nimg0.png,0,1,1,0\nimg1.png,0,1,1,1\nimg2.png,0,1,1,1\n"
             "img3.png,0,1,0,1\nimg4.png,0,1,0,0\nimg5.png,0,1,0,1\n");
  const auto r = test::run(test::kAuface + " eval aus " + (d / "p.csv").string() + " --manifest " +
                           (d / "m.jsonl").string() + " --folds --json " + (d / "f.json").string());
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(d / "f.json");
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j["folds"].size(), 3u);
  // fold 0: AU1 TP + FP -> 2/3, AU12 TN + TP -> 1; fold 1: both perfect; fold 2: AU1 FN + TN
  // -> 0, AU12 FP -> 0.
  EXPECT_DOUBLE_EQ(j["folds"][0]["mean_f1"].get<double>(), (2.0 / 3.0 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(j["folds"][1]["mean_f1"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["folds"][2]["mean_f1"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["mean_f1_over_folds"].get<double>(), ((2.0 / 3.0 + 1.0) / 2 + 1.0 + 0.0) / 3);
  EXPECT_DOUBLE_EQ(j["per_au_f1_over_folds"]["1"].get<double>(), (2.0 / 3.0 + 1.0 + 0.0) / 3);
  EXPECT_EQ(j["match"], "stem");
  const auto bad =
      test::run(test::kAuface + " eval aus " + (d / "p.csv").string() + " " + (d / "p.csv").string() + " --folds");
  EXPECT_EQ(bad.status, 2) << bad.out;
}
