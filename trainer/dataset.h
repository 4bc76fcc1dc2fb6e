#pragma once
// Training data: the manifest format every dataset is read through, a deterministic batch
// sampler, and the loader that turns rows into aligned crops (docs/datasets.md).
//
// Manifest: JSON Lines, one row per image, paths relative to the manifest's folder:
//   {"image": "images/s000_f01.png", "subject": "s000", "sequence": "s000", "frame": 1,
//    "landmarks": "images/s000_f01.pts" | [136 numbers], "mask": "masks/..png" (optional),
//    "landmarks5": [10 numbers] (optional: a dataset's own 5 points, eyes, nose, mouth corners,
//    which say which detected face is meant: `auface data landmarks`),
//    "au": {"1": 0, "12": 1, "4": 9} (FACS number -> 0 / 1; 9 or absent = not coded),
//    "params": "params/s000_f01.json" (optional ground truth, the render schema),
//    "split": "train" | "val" | "test", "fold": 0 (optional)}
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "model/face_model.h"
#include "trainer/train_step.h"

namespace auface::train {

struct Sample {
  std::string image;  // absolute (resolved against the manifest's folder)
  std::string subject, sequence;
  int64_t frame = 0;
  std::vector<float> landmarks;   // inline [136], or read from landmarks_file when loaded
  std::vector<float> landmarks5;  // [5, 2] or empty: eyes, nose tip, mouth corners (CelebA's)
  std::string landmarks_file, mask, params;
  std::map<int, int> au;  // FACS number -> 0 / 1 (coded entries only)
  std::string split = "train";
  int fold = -1;
};

struct Manifest {
  std::string path;
  std::vector<Sample> rows;
  // Rows of one split ({} = all) and, if fold >= 0, of that fold.
  Manifest select(const std::string& split, int fold = -1) const;
};

// InputError naming the file and the line for a row that is not valid.
Manifest read_manifest(const std::string& path);
// Paths are written relative to the manifest's folder; temporary file, then rename.
void write_manifest(const std::string& path, const std::vector<Sample>& rows);

// Batches as a pure function of (seed, batch index): a resumed run continues the exact
// sequence by its step number. Plain: a fresh permutation of the rows each epoch. Triplets:
// groups of F images of one subject (the identity-consistency term), subjects permuted each
// epoch. Labelled: plain, over the rows with at least one coded AU.
enum class Sampling { Plain, Triplets, Labelled };
Sampling sampling_from_name(const std::string& s);  // "plain" | "triplets" | "labelled"

class Sampler {
 public:
  Sampler(const Manifest& m, Sampling kind, int64_t batch, int64_t group, uint64_t seed);
  std::vector<size_t> batch(int64_t index) const;  // row indices into the manifest
  int64_t batches_per_epoch() const;

 private:
  Sampling kind_;
  int64_t batch_, group_;
  uint64_t seed_;
  std::vector<size_t> pool_;                   // plain / labelled: the rows drawn from
  std::vector<std::vector<size_t>> subjects_;  // triplets: rows per subject (>= group)
};

struct LoadOptions {
  int64_t size = 224;
  bool align = true;      // 5-point similarity crop from the landmarks (the front end's)
  bool skin_mask = true;  // the front end's skin mask (else the row's mask, else ones)
  int threads = 0;        // decoding threads (0: the machine's cores, at most one per row)
};

// The rows as the training step takes them; labels in the model's AU order (9 = not coded).
// Rows are decoded and prepared on `threads` threads; the batch is the same for any count
// (each row is a pure function of its file), and the error of a bad row is that of the first
// bad row in order.
Batch load_batch(const Manifest& m, const std::vector<size_t>& rows, const model::FaceModel& fm, const LoadOptions& o);

}  // namespace auface::train
