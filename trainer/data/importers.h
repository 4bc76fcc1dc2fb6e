#pragma once
// Dataset importers: each reads a dataset as it is distributed (its own folders, file names and
// annotation files) and returns manifest rows (trainer/data/dataset.h, docs/datasets.md). What does
// not fit (a labelled frame without its image, an image without a label row, a subject outside
// the fold lists) is counted and reported, not fatal; a root that is not the dataset is an
// InputError that says what was looked for.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "data/dataset.h"

namespace auface::data {

struct ImportReport {
  std::string dataset;
  std::map<std::string, int64_t> counts;  // e.g. "rows", "labelled frames without an image"
  std::vector<std::string> notes;         // one line per problem kind, with examples
  void add(const std::string& what, int64_t n = 1) { counts[what] += n; }
};

// BP4D-Spontaneous: frames <images>/<subject>/<task>/<number>.jpg (subject F001..M018, task
// T1..T8; any zero padding), occurrence labels <labels>/<subject>_<task>.csv (first column the
// frame number, a header naming the AU numbers, 0 / 1 / 9 = not coded). images: ROOT, or
// ROOT/BP4D-training, ROOT/BP4D_training, ROOT/2D; labels: ROOT/AUCoding/AU_OCC, ROOT/AU_OCC.
// One row per labelled frame; fold = the subject's part (0, 1, 2) of the subject-exclusive
// 3-fold lists of JAA-Net / ME-GraphAU (docs/datasets.md); test_fold >= 0 makes that part
// split "test" and the rest "train".
struct Bp4dOptions {
  std::string images, labels;  // empty: looked for under the root
  int every = 1;               // keep one labelled frame in `every` per sequence
  int test_fold = -1;
};
std::vector<Sample> import_bp4d(const std::string& root, const Bp4dOptions& o, ImportReport& report);

// The 3 parts of BP4D's 41 subjects (subject-exclusive folds of the AU literature).
const std::vector<std::vector<std::string>>& bp4d_folds();

// CelebA: images in img_align_celeba/ (or img_celeba/, the in-the-wild photos), identities
// (identity_CelebA.txt: "000001.jpg 2880"), 5 landmarks (list_landmarks_align_celeba.txt or
// list_landmarks_celeba.txt), and list_eval_partition.txt (0 train, 1 val, 2 test); each found
// in ROOT, ROOT/Img, ROOT/Anno or ROOT/Eval. subject "celeba_<identity>"; the 5 points go to
// landmarks5 (the 68 come from `auface data landmarks`).
struct CelebaOptions {
  std::string images = "auto";  // auto (aligned if present) | aligned | wild
};
std::vector<Sample> import_celeba(const std::string& root, const CelebaOptions& o, ImportReport& report);

// A folder of images (recursive, sorted): a .pts beside an image (same stem) is its
// landmarks; the subject is the folder `subject_level` levels below DIR (0: each image its
// own subject; default 1, or 0 when the images lie in DIR itself), the sequence the image's
// folder, the frame the last number in its name. labels: an AU table (au/labels.h: BP4D or
// OpenFace columns) whose rows are paired with the images by `match` (au::Match names).
struct FolderOptions {
  int subject_level = -1;  // -1: the default above
  std::string labels, match = "auto", label_key;
};
std::vector<Sample> import_folder(const std::string& dir, const FolderOptions& o, ImportReport& report);

// Manifests joined into one (stage 3's CelebA + two BP4D folds): the rows of each, in order,
// keeping only split `split` when it is not empty. A subject id that two inputs both use (two
// datasets naming people alike) is made distinct as "<manifest stem>/<id>" in every input that
// uses it ("<stem>_<position>" where two inputs share a stem), so triplets never join two
// people; reported.
std::vector<Sample> merge_manifests(const std::vector<std::string>& paths, const std::string& split,
                                    ImportReport& report);

// What `auface data info` prints.
struct ManifestInfo {
  int64_t rows = 0, subjects = 0, sequences = 0;
  std::map<std::string, int64_t> splits;             // split -> rows
  std::map<int, std::pair<int64_t, int64_t>> folds;  // fold -> (rows, subjects)
  struct Au {
    int64_t positive = 0, negative = 0, not_coded = 0;
  };
  std::map<int, Au> aus;  // FACS number -> counts
  int64_t landmarks_inline = 0, landmarks_file = 0, landmarks5_only = 0, landmarks_none = 0;
  int64_t missing_images = 0, missing_landmark_files = 0;
  std::vector<std::string> missing_examples;  // the first few missing paths
};
ManifestInfo describe(const Manifest& m, bool check_files = true);

}  // namespace auface::data
