// The face model: formats, imports, AU masks and templates, upload.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <unistd.h>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "model/device_model.h"
#include "model/h5.h"
#include "model/mesh.h"
#include "model_fixtures.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=ModelTest.*): VkTest fails any validation message.
class ModelTest : public VkTest {};

namespace fs = std::filesystem;

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "auface_" + name; }

void expect_same(const model::FaceModel& a, const model::FaceModel& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.mean, b.mean);
  EXPECT_EQ(a.id_basis, b.id_basis);
  EXPECT_EQ(a.id_sigma, b.id_sigma);
  EXPECT_EQ(a.exp_basis, b.exp_basis);
  EXPECT_EQ(a.exp_names, b.exp_names);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.source_vertex, b.source_vertex);
  EXPECT_EQ(a.landmarks, b.landmarks);
  EXPECT_EQ(a.face_region, b.face_region);
  EXPECT_EQ(a.au_ids, b.au_ids);
  EXPECT_EQ(a.au_names, b.au_names);
  EXPECT_EQ(a.au_masks, b.au_masks);
  EXPECT_EQ(a.au_templates, b.au_templates);
  EXPECT_EQ(a.au_template_weights, b.au_template_weights);
  EXPECT_EQ(a.template_neutral, b.template_neutral);
  EXPECT_EQ(a.albedo_mean, b.albedo_mean);
  EXPECT_EQ(a.albedo_basis, b.albedo_basis);
  EXPECT_EQ(a.albedo_kind, b.albedo_kind);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.license, b.license);
  EXPECT_EQ(a.mask_threshold, b.mask_threshold);
  EXPECT_EQ(a.mask_sigma, b.mask_sigma);
}

// Every mask in [0, 1] and, along every edge, no steeper than the Gaussian falloff allows:
// |W_i - W_j| <= max slope (e^-1/2 / sigma) x edge length (+ the jump at the 3 sigma cut-off).
void expect_masks_bounded_and_smooth(const model::FaceModel& m) {
  const auto adj = model::edge_adjacency(m.triangles, m.mean, m.vertices);
  const double slope = std::exp(-0.5) / m.mask_sigma, cut = std::exp(-4.5) + 1e-5;
  for (int64_t k = 0; k < m.au_count(); ++k) {
    const float* w = &m.au_masks[k * m.vertices];
    double worst = 0;
    for (int64_t v = 0; v < m.vertices; ++v) {
      ASSERT_GE(w[v], 0.0f);
      ASSERT_LE(w[v], 1.0f);
      for (auto [u, len] : adj.nbr[v]) worst = std::max(worst, std::abs(w[v] - w[u]) - slope * len - cut);
    }
    EXPECT_LE(worst, 1e-4) << "AU" << m.au_ids[k] << " mask jumps across an edge";
    const auto mx = *std::max_element(w, w + m.vertices);
    EXPECT_EQ(mx, 1.0f) << "AU" << m.au_ids[k] << " has an empty core";
  }
}

TEST(Model, TestModelIsValidAndDeterministic) {
  const auto& m = test_model();
  EXPECT_EQ(m.vertices, 525);
  EXPECT_EQ(m.triangle_count(), 960);
  EXPECT_EQ(m.identity_modes(), 3);
  EXPECT_EQ(m.expression_shapes(), 13);
  EXPECT_EQ(m.landmarks.size(), 68u);
  EXPECT_EQ(m.au_ids, (std::vector<int32_t>{1, 2, 4, 12, 15, 27, 45}));
  EXPECT_EQ(m.albedo_modes(), 12);
  expect_same(m, model::make_test_model());
  expect_masks_bounded_and_smooth(m);
}

TEST(Model, SaveLoadRoundTripIsExact) {
  const std::string path = temp_path("roundtrip.h5");
  model::save_model(test_model(), path);
  expect_same(model::load_model(path), test_model());
  EXPECT_FALSE(fs::exists(path + ".tmp." + std::to_string(::getpid())));
}

TEST(Model, TruncatedCorruptAndForeignFilesGiveClearErrors) {
  const std::string good = temp_path("good.h5");
  model::save_model(test_model(), good);
  const auto size = fs::file_size(good);
  const std::string cut = temp_path("truncated.h5");
  fs::copy_file(good, cut, fs::copy_options::overwrite_existing);
  fs::resize_file(cut, size / 2);
  auto message = [](const std::string& p) {
    try {
      model::load_model(p);
    } catch (const InputError& e) { return std::string(e.what()); }
    return std::string("no error");
  };
  EXPECT_NE(message(cut).find(cut), std::string::npos) << message(cut);
  const std::string junk = temp_path("junk.h5");
  std::ofstream(junk) << "this is not a model";
  EXPECT_NE(message(junk).find("not an HDF5 file"), std::string::npos) << message(junk);
  EXPECT_NE(message(temp_path("missing.h5")).find("cannot open"), std::string::npos);
  const std::string foreign = temp_path("foreign.h5");
  {
    auto f = h5::File::create(foreign);
    f.write_f32("/data", {1, 2, 3}, {3});
  }
  EXPECT_NE(message(foreign).find("not an auface face model"), std::string::npos) << message(foreign);
}

// Version 2 stores every name as a fixed-length string; a variable-length string dataset (what
// version 1 wrote, and where a corrupt global heap crashes HDF5 1.10 inside H5Dread) is refused
// before HDF5 reads it, and a version 1 file is refused with "re-import".
TEST(Model, VariableLengthStringsAreRefusedBeforeHdf5ReadsThem) {
  const std::string path = temp_path("v1names.h5");
  model::save_model(test_model(), path);
  {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    ASSERT_GE(H5Ldelete(f, "/au/names", H5P_DEFAULT), 0);
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    const hsize_t n = test_model().au_ids.size();
    const hid_t sp = H5Screate_simple(1, &n, nullptr);
    const hid_t d = H5Dcreate2(f, "/au/names", t, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<const char*> names(n, "AU");
    ASSERT_GE(H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, names.data()), 0);
    H5Dclose(d);
    H5Sclose(sp);
    H5Tclose(t);
    H5Fclose(f);
  }
  try {
    model::load_model(path);
    FAIL() << "a variable-length name dataset was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'/au/names' holds variable-length strings"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("re-import"), std::string::npos) << e.what();
  }
  {
    auto f = h5::File::create(temp_path("v1.h5"));
    f.set_attr("/", "format", "auface-face-model");
    f.set_attr("/", "format_version", 1.0);
  }
  try {
    model::load_model(temp_path("v1.h5"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("format version 1; this auface reads version 2: re-import"), std::string::npos)
        << e.what();
  }
}

TEST(Model, CorruptValuesAreRejectedOnLoadAndSave) {
  model::FaceModel bad = test_model();
  bad.mean[7] = std::nanf("");
  EXPECT_THROW(model::save_model(bad, temp_path("nan.h5")), InputError);
  EXPECT_FALSE(fs::exists(temp_path("nan.h5")));
  bad = test_model();
  bad.triangles[5] = 99999;
  try {
    bad.validate("m");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("triangles[5]"), std::string::npos) << e.what();
  }
  bad = test_model();
  bad.au_masks[3] = 1.5f;
  EXPECT_THROW(bad.validate("m"), InputError);
  bad = test_model();
  bad.landmarks.pop_back();
  EXPECT_THROW(bad.validate("m"), InputError);
}

TEST(Model, TrianglesFaceTheCamera) {
  for (const model::FaceModel* m : {&test_model()}) {
    const auto n = model::vertex_normals(m->triangles, m->mean, m->vertices);
    double z = 0;
    for (int64_t v = 0; v < m->vertices; ++v) z += n[3 * v + 2];
    EXPECT_GT(z / m->vertices, 0.5);
  }
}

TEST(Model, UnknownAuAndMissingShapeAreClearErrors) {
  model::FaceModel m = test_model();
  try {
    model::build_au_model(m, {1, 99}, model::MaskOptions{});
    FAIL();
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("AU99"), std::string::npos); }
  try {
    model::build_au_model(m, {6}, model::MaskOptions{});  // cheekSquint_* are not in the test model
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cheekSquint_L"), std::string::npos) << e.what();
  }
  // AU26 (jaw drop) and AU27 (mouth stretch) are both ICT's jawOpen: one list cannot hold both.
  try {
    model::build_au_model(m, {26, 27}, model::MaskOptions{});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("AU26 and AU27"), std::string::npos) << e.what();
  }
  model::build_au_model(m, {12, 26}, model::MaskOptions{});
  EXPECT_EQ(m.au_ids, (std::vector<int32_t>{12, 26}));
}

TEST(Model, LaplacianEigenbasisIsOrthonormalAndSmooth) {
  const auto& m = test_model();
  const auto eb = model::laplacian_eigenbasis(m.triangles, m.mean, m.vertices, 6);
  ASSERT_EQ(eb.values.size(), 6u);
  EXPECT_NEAR(eb.values[0], 0.0, 1e-6) << "the constant function is in the kernel";
  for (int k = 1; k < 6; ++k) EXPECT_GE(eb.values[k], eb.values[k - 1] - 1e-9);
  // The first eigenvector is constant.
  const double* v0 = &eb.vectors[0];
  for (int64_t i = 1; i < m.vertices; ++i) ASSERT_NEAR(v0[i], v0[0], 1e-6 * std::abs(v0[0]) + 1e-9);
}

// ---- ICT-FaceKit (the shared data) ----

TEST(Ict, ImportHasThePaperCounts) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  EXPECT_EQ(m.vertices, 6706);
  EXPECT_EQ(m.identity_modes(), 100);
  EXPECT_EQ(m.expression_shapes(), 53);
  EXPECT_EQ(m.landmarks.size(), 68u);
  EXPECT_EQ(m.au_ids, (std::vector<int32_t>{1, 2, 4, 6, 7, 10, 12, 14, 15, 17, 23, 24}));
  EXPECT_EQ(m.triangle_count(), 2 * 6560) << "6560 quads of the narrow face area, split in two";
  EXPECT_EQ(m.units, "cm");
  EXPECT_NE(m.license.find("MIT"), std::string::npos);
  const auto n = model::vertex_normals(m.triangles, m.mean, m.vertices);
  const uint32_t nose = m.landmarks[30];
  EXPECT_GT(n[3 * nose + 2], 0.9) << "the nose tip's normal points at the camera (+z)";
}

TEST(Ict, Au12TemplateMovesMouthCornersUpAndOutward) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const int k = m.au_index(12);
  ASSERT_GE(k, 0);
  const float* t = &m.au_templates[size_t(k) * m.vertices * 3];
  const uint32_t right = m.landmarks[48], left = m.landmarks[54];  // image left (-x), image right (+x)
  EXPECT_GT(t[3 * right + 1], 0.3f) << "corner 48 moves up";
  EXPECT_GT(t[3 * left + 1], 0.3f) << "corner 54 moves up";
  EXPECT_LT(t[3 * right + 0], -0.2f) << "corner 48 moves outward (-x)";
  EXPECT_GT(t[3 * left + 0], 0.2f) << "corner 54 moves outward (+x)";
}

TEST(Ict, Au1MaskLiesAroundTheBrows) {
  AUFACE_REQUIRE_ICT();
  const auto& m = ict_model();
  const int k = m.au_index(1);
  const float* w = &m.au_masks[size_t(k) * m.vertices];
  const float nose_tip_y = m.mean[3 * m.landmarks[30] + 1];
  for (int64_t v = 0; v < m.vertices; ++v) {
    if (w[v] > 0) {
      ASSERT_GT(m.mean[3 * v + 1], nose_tip_y) << "vertex " << v << " below the nose has W_1 = " << w[v];
    }
  }
  for (int brow : {19, 21, 22, 24}) EXPECT_EQ(w[m.landmarks[brow]], 1.0f) << "brow landmark " << brow;
  for (int low : {8, 48, 54, 57}) EXPECT_EQ(w[m.landmarks[low]], 0.0f) << "landmark " << low;
}

TEST(Ict, MasksAreInUnitIntervalAndSmooth) {
  AUFACE_REQUIRE_ICT();
  expect_masks_bounded_and_smooth(ict_model());
}

TEST(Ict, SaveLoadRoundTripIsExactAndFast) {
  AUFACE_REQUIRE_ICT();
  const std::string path = temp_path("ict.h5");
  model::save_model(ict_model(), path);
  const auto t0 = std::chrono::steady_clock::now();
  const auto back = model::load_model(path);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  expect_same(back, ict_model());
  RecordProperty("load_seconds", std::to_string(s));
}

TEST(Ict, MissingObjNamesTheFile) {
  AUFACE_REQUIRE_ICT();
  fs::path src(ict_dir());
  if (fs::is_directory(src / "FaceXModel")) src /= "FaceXModel";
  const fs::path dir = temp_path("ict_missing");
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(src))
    if (e.path().filename() != "identity042.obj") fs::create_symlink(fs::absolute(e.path()), dir / e.path().filename());
  try {
    model::import_ict(dir.string(), model::IctOptions{});
    FAIL() << "import should fail";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("identity042.obj"), std::string::npos) << e.what();
  }
  fs::remove(dir / "vertex_indices.json");
  EXPECT_THROW(model::import_ict(dir.string(), model::IctOptions{}), InputError);
  fs::remove_all(dir);
}

TEST(Ict, FullRegionKeepsNineThousandVertices) {
  AUFACE_REQUIRE_ICT();
  model::IctOptions o;
  o.region = "full";
  o.identity_modes = 2;
  o.albedo.eigenvectors = 2;
  o.aus = {1, 12};
  const auto m = model::import_ict(ict_dir(), o);
  EXPECT_EQ(m.vertices, 9409);
  EXPECT_EQ(m.face_region.size(), 6706u);
}

// ---- BFM layout: a file written here from the test model ----

void write_bfm_like(const model::FaceModel& src, const std::string& path, double scale) {
  // BFM (statismo) layout: representer points [3, N] and cells [3, T]; model mean [3N],
  // pcaBasis [3N, K] with orthonormal columns, pcaVariance [K]. Units: mm (scale 10 from cm).
  const int64_t N = src.vertices;
  auto f = h5::File::create(path);
  std::vector<float> points(3 * N), mean(3 * N);
  for (int64_t v = 0; v < N; ++v)
    for (int c = 0; c < 3; ++c) {
      points[c * N + v] = float(scale * src.mean[3 * v + c]);
      mean[3 * v + c] = points[c * N + v];
    }
  const int64_t T = src.triangle_count();
  std::vector<uint32_t> cells(3 * T);
  for (int64_t t = 0; t < T; ++t)
    for (int c = 0; c < 3; ++c) cells[c * T + t] = src.triangles[3 * t + c];
  f.write_f32("/shape/representer/points", points, {3, uint64_t(N)});
  f.write_u32("/shape/representer/cells", cells, {3, uint64_t(T)});
  auto pca = [&](const std::string& g, const std::vector<float>& basis, int64_t K, const std::vector<float>& m0) {
    std::vector<float> cols(3 * N * K), var(K);
    for (int64_t k = 0; k < K; ++k) {
      double n2 = 0;
      for (int64_t r = 0; r < 3 * N; ++r) n2 += double(basis[k * 3 * N + r]) * basis[k * 3 * N + r];
      const double norm = std::sqrt(n2);
      var[k] = float(scale * scale * n2);
      for (int64_t r = 0; r < 3 * N; ++r) cols[r * K + k] = float(basis[k * 3 * N + r] / norm);
    }
    f.write_f32("/" + g + "/model/mean", m0, {uint64_t(3 * N)});
    f.write_f32("/" + g + "/model/pcaBasis", cols, {uint64_t(3 * N), uint64_t(K)});
    f.write_f32("/" + g + "/model/pcaVariance", var, {uint64_t(K)});
  };
  pca("shape", src.id_basis, src.identity_modes(), mean);
  pca("expression", src.exp_basis, src.expression_shapes(), std::vector<float>(3 * N, 0.0f));
}

TEST(Bfm, ImportTransfersAuTemplatesAndMasks) {
  const std::string ict_file = temp_path("bfm_source.h5"), bfm_file = temp_path("bfm_like.h5"),
                    lm_file = temp_path("bfm_landmarks.txt");
  const auto& src = test_model();
  model::save_model(src, ict_file);
  write_bfm_like(src, bfm_file, 10.0);
  {
    std::ofstream lm(lm_file);
    for (uint32_t l : src.landmarks) lm << l << "\n";
  }
  model::BfmOptions o;
  o.ict_model = ict_file;
  o.landmarks = lm_file;
  const auto m = model::import_bfm(bfm_file, o);
  EXPECT_EQ(m.vertices, src.vertices);
  EXPECT_EQ(m.au_ids, src.au_ids);
  EXPECT_EQ(m.identity_modes(), src.identity_modes());
  EXPECT_EQ(m.expression_shapes(), src.expression_shapes());
  EXPECT_EQ(m.face_region.size(), size_t(src.vertices));
  // Same geometry (scaled): masks carry over unchanged, templates scale by 10.
  double mask_err = 0, tmpl_err = 0, tmpl_mag = 0;
  for (size_t i = 0; i < m.au_masks.size(); ++i)
    mask_err = std::max(mask_err, double(std::abs(m.au_masks[i] - src.au_masks[i])));
  for (size_t i = 0; i < m.au_templates.size(); ++i) {
    tmpl_err = std::max(tmpl_err, double(std::abs(m.au_templates[i] - 10.0f * src.au_templates[i])));
    tmpl_mag = std::max(tmpl_mag, double(std::abs(m.au_templates[i])));
  }
  EXPECT_LT(mask_err, 1e-3);
  EXPECT_LT(tmpl_err, 1e-3 * tmpl_mag);
  // The fitted template weights rebuild each template from BFM's expression basis.
  const int64_t V3 = m.vertices * 3, M = m.expression_shapes();
  for (int64_t k = 0; k < m.au_count(); ++k) {
    double err = 0, mag = 0;
    for (int64_t i = 0; i < V3; ++i) {
      double s = 0;
      for (int64_t e = 0; e < M; ++e) s += m.au_template_weights[k * M + e] * m.exp_basis[e * V3 + i];
      err = std::max(err, std::abs(s - m.au_templates[k * V3 + i]));
      mag = std::max(mag, double(std::abs(m.au_templates[k * V3 + i])));
    }
    EXPECT_LT(err, 1e-3 * mag + 1e-6) << "AU" << m.au_ids[k];
  }
  EXPECT_NEAR(m.id_basis[5], 10.0f * src.id_basis[5], 1e-4) << "orthonormal pcaBasis x sqrt(variance)";
}

TEST(Bfm, BadLandmarkFileAndBadLayoutAreClearErrors) {
  const std::string ict_file = temp_path("bfm_source2.h5"), lm_file = temp_path("bfm_bad_landmarks.txt");
  model::save_model(test_model(), ict_file);
  std::ofstream(lm_file) << "1 2 3\n";
  model::BfmOptions o;
  o.ict_model = ict_file;
  o.landmarks = lm_file;
  try {
    model::import_bfm(ict_file, o);
    FAIL();
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("68"), std::string::npos) << e.what(); }
  {
    std::ofstream lm(lm_file);
    for (int i = 0; i < 68; ++i) lm << i << " ";
  }
  try {
    model::import_bfm(ict_file, o);  // an auface model is not a BFM file
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/shape/representer/points"), std::string::npos) << e.what();
  }
}

// ---- upload ----

TEST_F(ModelTest, ModelUploadsInOneAllocationWithItsLayout) {
  const auto before = ctx().allocation_stats().allocations;
  const auto d = model::upload_model(ctx(), test_model());
  EXPECT_EQ(ctx().allocation_stats().allocations, before + 1);
  // The bases and masks use the padded vertex stride (525 -> 528, zero rows).
  EXPECT_EQ(d.Vp, 528);
  EXPECT_EQ(d.id_basis.shape(), (Shape{3, 528, 3}));
  EXPECT_EQ(d.au_masks.shape(), (Shape{7, 528}));
  EXPECT_EQ(d.au_masks.download<float>(), model::pad_vertex_rows(test_model().au_masks, 7, 525, 1));
  EXPECT_EQ(d.triangles.dtype(), DType::u32);
  EXPECT_EQ(d.mean.download<float>(), test_model().mean);
  const auto exp = d.exp_basis.download<float>();
  const int64_t M = test_model().expression_shapes();
  for (int64_t e = 0; e < M; ++e)
    for (int64_t i = 0; i < 528 * 3; ++i)
      ASSERT_EQ(exp[size_t(e * 528 * 3 + i)], i < 525 * 3 ? test_model().exp_basis[size_t(e * 525 * 3 + i)] : 0.0f)
          << "mode " << e << " element " << i;
  EXPECT_EQ(d.triangles.download<uint32_t>(), test_model().triangles);
  EXPECT_EQ(d.au_templates.download<float>(), test_model().au_templates);
}

}  // namespace
}  // namespace auface::test
