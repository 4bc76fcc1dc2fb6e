// Dataset importers (trainer/data/importers.h) on fixtures written here in each dataset's real
// layout, `auface data info`'s counts, and `auface data landmarks` on the Debian portraits.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "cli_util.h"
#include "data/importers.h"
#include "error.h"
#include "io/image.h"
#include "io/landmarks.h"

namespace fs = std::filesystem;
using auface::test::kAuface;
using auface::test::run;

namespace auface::data {
namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("importers_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << s;
}

void write_frame(const fs::path& p) {
  fs::create_directories(p.parent_path());
  io::write_image(p.string(), io::Image{8, 8, 3, std::vector<float>(8 * 8 * 3, 0.5f)});
}

const std::string kCount = "labelled frames without an image (skipped)";

TEST(Importers, Bp4dFoldListsAreTheThreeSubjectExclusiveParts) {
  std::set<std::string> all;
  size_t n = 0;
  for (const auto& part : bp4d_folds()) {
    n += part.size();
    all.insert(part.begin(), part.end());
  }
  EXPECT_EQ(n, 41u);
  EXPECT_EQ(all.size(), 41u) << "no subject in two parts";
  EXPECT_EQ(bp4d_folds()[0][0], "F001");
  EXPECT_EQ(bp4d_folds()[2].size(), 13u);
}

// BP4D as distributed: BP4D-training/<subject>/<task>/<frame>.jpg (zero padded),
// AUCoding/AU_OCC/<subject>_<task>.csv with the frame column "0" and 9 = not coded; one
// labelled frame lacks its image, one label file lacks its frames, one frame its label row.
TEST(Importers, Bp4dReadsTheLayoutKeepsUnknownsAndReportsMismatches) {
  const fs::path root = fresh_dir("bp4d");
  for (const char* seq : {"F001/T1", "M011/T2", "F007/T8"})
    for (int f = 20; f < 25; ++f) {
      char name[16];
      std::snprintf(name, sizeof name, "%04d.jpg", f);
      write_frame(root / "BP4D-training" / seq / name);
    }
  write_frame(root / "BP4D-training" / "F007/T8/0099.jpg");  // no label row
  for (const char* stem : {"F001_T1", "M011_T2", "F007_T8", "F002_T3"}) {
    std::string csv = "0,1,2,4,12\n";
    for (int f = 20; f < 26; ++f)
      csv += std::to_string(f) + "," + std::to_string(f % 2) + ",0,9," + (f == 21 ? "9" : "1") + "\n";
    write_text(root / "AUCoding/AU_OCC" / (std::string(stem) + ".csv"), csv);
  }
  ImportReport report;
  Bp4dOptions o;
  o.test_fold = 2;
  const std::vector<Sample> rows = import_bp4d(root.string(), o, report);
  ASSERT_EQ(rows.size(), 15u);  // 3 sequences x frames 20..24 (25 has no image)
  EXPECT_EQ(report.counts.at(kCount), 3);
  EXPECT_EQ(report.counts.at("label files without a frame folder (skipped)"), 1);
  EXPECT_EQ(report.counts.at("frames without a label row (not imported)"), 1);
  EXPECT_EQ(report.counts.at("subjects"), 3);
  const Sample& r = rows[1];  // F001 T1 frame 21
  EXPECT_EQ(r.subject, "F001");
  EXPECT_EQ(r.sequence, "F001_T1");
  EXPECT_EQ(r.frame, 21);
  EXPECT_EQ(fs::path(r.image).filename(), "0021.jpg");
  EXPECT_EQ(r.au.at(1), 1);
  EXPECT_EQ(r.au.at(2), 0);
  EXPECT_EQ(r.au.count(4), 0u) << "9 stays not coded";
  EXPECT_EQ(r.au.count(12), 0u);
  EXPECT_EQ(rows[0].au.at(12), 1);
  std::map<std::string, int> fold;
  for (const auto& s : rows) {
    fold[s.subject] = s.fold;
    EXPECT_EQ(s.split, s.subject == "F007" ? "test" : "train") << s.subject;
  }
  EXPECT_EQ(fold["F001"], 0);
  EXPECT_EQ(fold["M011"], 1);
  EXPECT_EQ(fold["F007"], 2);
  // every: one labelled frame in 2 per sequence.
  ImportReport r2;
  o.every = 2;
  EXPECT_EQ(import_bp4d(root.string(), o, r2).size(), 9u);
  // Not BP4D: says what was looked for.
  ImportReport r3;
  try {
    import_bp4d(fresh_dir("not_bp4d").string(), {}, r3);
    FAIL();
  } catch (const InputError& e) { EXPECT_NE(std::string(e.what()).find("F001/T1"), std::string::npos) << e.what(); }
}

// CelebA as distributed: Img/img_align_celeba/, Anno/identity_CelebA.txt, the aligned 5-point
// list (count line, header line, rows), Eval/list_eval_partition.txt.
TEST(Importers, CelebaReadsIdentitiesLandmarksAndPartition) {
  const fs::path root = fresh_dir("celeba");
  std::string ids,
      lms =
          "3\nlefteye_x lefteye_y righteye_x righteye_y nose_x nose_y leftmouth_x leftmouth_y rightmouth_x "
          "rightmouth_y\n",
      part;
  for (int i = 1; i <= 4; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d.jpg", i);
    if (i != 3) write_frame(root / "Img/img_align_celeba" / name);
    ids += std::string(name) + " " + std::to_string(7 + i % 2) + "\n";
    if (i != 4) lms += std::string(name) + "   69  109  106  113   77  142   73  152  108  154\n";
    part += std::string(name) + " " + std::to_string(i % 3) + "\n";
  }
  write_text(root / "Anno/identity_CelebA.txt", ids);
  write_text(root / "Anno/list_landmarks_align_celeba.txt", lms);
  write_text(root / "Eval/list_eval_partition.txt", part);
  ImportReport report;
  const std::vector<Sample> rows = import_celeba(root.string(), {}, report);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(report.counts.at("listed images not found (skipped)"), 1);
  EXPECT_EQ(report.counts.at("images without 5-point landmarks"), 1);
  EXPECT_EQ(rows[0].subject, "celeba_8");
  EXPECT_EQ(rows[1].subject, "celeba_7");
  EXPECT_EQ(rows[0].split, "val");
  EXPECT_EQ(rows[1].split, "test");
  EXPECT_EQ(rows[2].split, "val");  // 000004: 4 % 3 = 1
  ASSERT_EQ(rows[0].landmarks5.size(), 10u);
  EXPECT_FLOAT_EQ(rows[0].landmarks5[0], 69.5f) << "pixel centres at +0.5";
  EXPECT_TRUE(rows[2].landmarks5.empty());
  // The round trip keeps the 5 points.
  const fs::path m = root / "m.jsonl";
  write_manifest(m.string(), rows);
  EXPECT_EQ(read_manifest(m.string()).rows[0].landmarks5, rows[0].landmarks5);
  fs::remove(root / "Anno/identity_CelebA.txt");
  ImportReport r2;
  EXPECT_THROW(import_celeba(root.string(), {}, r2), InputError);
}

// A folder: subjects from the first level, .pts beside images, labels paired by file stem.
TEST(Importers, FolderTakesSubjectsLandmarksAndLabels) {
  const fs::path root = fresh_dir("folder");
  write_frame(root / "imgs/ann/s1/frame_003.png");
  write_frame(root / "imgs/ann/s1/frame_004.png");
  write_frame(root / "imgs/bob/x.jpg");
  io::write_pts((root / "imgs/ann/s1/frame_003.pts").string(), std::vector<float>(136, 4.0f));
  write_text(root / "labels.csv", "file,AU06_c,AU12_c\nframe_003,1,0\nx,0,1\n");
  FolderOptions o;
  o.labels = (root / "labels.csv").string();
  ImportReport report;
  const std::vector<Sample> rows = import_folder((root / "imgs").string(), o, report);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].subject, "ann");
  EXPECT_EQ(rows[0].sequence, "ann/s1");
  EXPECT_EQ(rows[0].frame, 3);
  EXPECT_EQ(fs::path(rows[0].landmarks_file).filename(), "frame_003.pts");
  EXPECT_TRUE(rows[1].landmarks_file.empty());
  EXPECT_EQ(rows[2].subject, "bob");
  EXPECT_EQ(rows[0].au.at(6), 1);
  EXPECT_EQ(rows[0].au.at(12), 0);
  EXPECT_TRUE(rows[1].au.empty()) << "frame_004 has no label row";
  EXPECT_EQ(rows[2].au.at(12), 1);
  EXPECT_EQ(report.counts.at("rows with labels"), 2);
  o.subject_level = 2;
  ImportReport r2;
  EXPECT_EQ(import_folder((root / "imgs").string(), o, r2)[0].subject, "s1");
  write_text(root / "other.csv", "file,AU06_c\nnothing,1\n");
  o.labels = (root / "other.csv").string();
  ImportReport r3;
  EXPECT_THROW(import_folder((root / "imgs").string(), o, r3), InputError) << "labels that name no image";
}

// Two datasets into one: paths still resolve from the new folder, a split filter, a subject id
// both use kept apart, and each row's source.
TEST(Importers, MergeJoinsManifestsAndKeepsSubjectsApart) {
  const fs::path root = fresh_dir("merge");
  auto manifest = [&](const std::string& name, const std::vector<std::pair<std::string, std::string>>& subject_split) {
    std::vector<Sample> rows;
    for (size_t i = 0; i < subject_split.size(); ++i) {
      Sample s;
      s.image = (root / name / ("i" + std::to_string(i) + ".png")).string();
      s.subject = subject_split[i].first;
      s.sequence = s.subject;
      s.split = subject_split[i].second;
      rows.push_back(s);
    }
    fs::create_directories(root / name);
    write_manifest((root / name / "m.jsonl").string(), rows);
    return (root / name / "m.jsonl").string();
  };
  const std::string a = manifest("celeba", {{"celeba_1", "train"}, {"celeba_2", "val"}, {"x", "train"}});
  const std::string b = manifest("bp4d", {{"F001", "train"}, {"x", "train"}, {"F007", "test"}});
  ImportReport report;
  const std::vector<Sample> rows = merge_manifests({a, b}, "train", report);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].subject, "celeba_1");
  EXPECT_EQ(rows[1].subject, "m_1/x");  // both files are m.jsonl: their positions tell them apart
  EXPECT_EQ(rows[2].subject, "F001");
  EXPECT_EQ(rows[3].subject, "m_2/x");
  EXPECT_EQ(report.counts.at("rows whose subject id another input also uses (renamed <manifest stem>/<id>)"), 2);
  write_manifest((root / "mix.jsonl").string(), rows);
  const Manifest back = read_manifest((root / "mix.jsonl").string());
  EXPECT_EQ(back.rows[2].image, (root / "bp4d" / "i0.png").string());
  EXPECT_EQ(rows[0].source, "m_1") << "each row keeps its input as its source (mixed sampling's key)";
  EXPECT_EQ(back.rows[2].source, "m_2");
  ImportReport r2;
  EXPECT_THROW(merge_manifests({a}, "", r2), InputError);
}

TEST(Importers, DescribeCountsBaseRatesFoldsAndMissingFiles) {
  const fs::path root = fresh_dir("describe");
  write_frame(root / "a.png");
  Manifest m;
  for (int i = 0; i < 4; ++i) {
    Sample s;
    s.image = (root / (i < 3 ? "a.png" : "gone.png")).string();
    s.subject = i < 2 ? "p" : "q";
    s.sequence = s.subject;
    s.fold = i % 2;
    if (i < 3) s.au[12] = i == 0 ? 1 : 0;
    if (i == 1) s.landmarks_file = (root / "none.pts").string();
    m.rows.push_back(s);
  }
  const ManifestInfo info = describe(m);
  EXPECT_EQ(info.rows, 4);
  EXPECT_EQ(info.subjects, 2);
  EXPECT_EQ(info.folds.at(0).first, 2);
  EXPECT_EQ(info.folds.at(1).second, 2);
  EXPECT_EQ(info.aus.at(12).positive, 1);
  EXPECT_EQ(info.aus.at(12).negative, 2);
  EXPECT_EQ(info.aus.at(12).not_coded, 1);
  EXPECT_EQ(info.missing_images, 1);
  EXPECT_EQ(info.missing_landmark_files, 1);
  EXPECT_EQ(info.landmarks_none, 3);
}

// The commands end to end: import, info --json, landmarks on the two portraits (dlib), and a
// refused overwrite.
TEST(Importers, DataCommandsImportDescribeAndDetect) {
  const char* portraits = std::getenv("AUFACE_PORTRAITS_DIR");
  if (!portraits || !fs::exists("/usr/share/dlib/shape_predictor_68_face_landmarks.dat"))
    GTEST_SKIP() << "needs AUFACE_PORTRAITS_DIR and libdlib-data";
  const fs::path root = fresh_dir("cli");
  fs::create_directories(root / "people/alice");
  fs::create_directories(root / "people/grace");
  fs::copy_file(fs::path(portraits) / "astronaut.png", root / "people/alice/1.png");
  fs::copy_file(fs::path(portraits) / "grace_hopper.jpg", root / "people/grace/1.jpg");
  write_frame(root / "people/grace/blank.png");  // no face
  const std::string m = (root / "m.jsonl").string();
  const auto imported = run(kAuface + " data import-folder " + (root / "people").string() + " -o " + m);
  ASSERT_EQ(imported.status, 0) << imported.out;
  EXPECT_NE(imported.out.find("3 rows, 2 subjects"), std::string::npos) << imported.out;
  EXPECT_EQ(run(kAuface + " data import-folder " + (root / "people").string() + " -o " + m).status, 2) << "exists";
  const auto detected = run(kAuface + " data landmarks " + m + " --quiet");
  ASSERT_EQ(detected.status, 0) << detected.out;
  EXPECT_NE(detected.out.find("2 rows detected, 1 failed"), std::string::npos) << detected.out;
  const auto info = run(kAuface + " data info " + m + " --json");
  ASSERT_EQ(info.status, 0) << info.out;
  const auto j = nlohmann::json::parse(info.out.substr(info.out.find('{')));
  EXPECT_EQ(j["landmarks"]["file"], 2);
  EXPECT_EQ(j["landmarks"]["none"], 1);
  const Manifest back = read_manifest(m);
  const std::vector<float> lm = io::read_landmarks(back.rows[0].landmarks_file);
  // The astronaut's face: landmarks inside the upper middle of the 512 x 512 photo.
  for (size_t k = 0; k < 68; ++k) {
    EXPECT_GT(lm[2 * k], 150.0f);
    EXPECT_LT(lm[2 * k], 300.0f);
    EXPECT_LT(lm[2 * k + 1], 220.0f);
  }
}

}  // namespace
}  // namespace auface::data
