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
//    "split": "train" | "val" | "test", "fold": 0 (optional),
//    "source": "celeba" (optional: the dataset a merged row came from; mixed sampling's key)}
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "data/batch.h"
#include "model/face_model.h"

namespace auface::data {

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
  std::string source;  // {} for a manifest that is one dataset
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
// epoch. Labelled: plain, over the rows with at least one coded AU. Mixed: each batch takes a
// fixed share from each source (the rows' "source", e.g. CelebA and BP4D in stage 3), in
// groups of F images of one subject when group >= 2; each source cycles through its own
// epochs, so a small source repeats while a large one is still on its first pass.
enum class Sampling { Plain, Triplets, Labelled, Mixed };
Sampling sampling_from_name(const std::string& s);  // "plain" | "triplets" | "labelled" | "mixed"

class Sampler {
 public:
  // mix: source -> share of each batch (Mixed only; shares are normalised, and each source's
  // number of groups per batch is its share of batch / group by largest remainders).
  Sampler(const Manifest& m, Sampling kind, int64_t batch, int64_t group, uint64_t seed,
          const std::map<std::string, double>& mix = {});
  std::vector<size_t> batch(int64_t index) const;  // row indices into the manifest
  int64_t batches_per_epoch() const;               // of the pool that takes longest to go through
  int64_t group() const { return group_; }         // consecutive rows of one subject (1: none)

 private:
  // Units drawn without replacement each epoch: single rows, or a subject's rows (>= group)
  // from which `group` are picked; `quota` units per batch.
  struct Pool {
    std::string name;
    std::vector<std::vector<size_t>> units;
    int64_t quota = 0;
    uint64_t seed = 0;
  };
  int64_t batch_, group_;
  std::vector<Pool> pools_;
};

struct LoadOptions {
  int64_t size = 224;
  bool align = true;      // 5-point similarity crop from the landmarks (the front end's)
  bool skin_mask = true;  // the front end's skin mask (else the row's mask, else ones)
  int threads = 0;        // decoding threads (0: the machine's cores, at most one per row)
  int64_t group = 1;      // rows per subject group in the batch (the sampler's group)
};

// The rows as the training step takes them; labels in the model's AU order (9 = not coded).
// Rows are decoded and prepared on `threads` threads; the batch is the same for any count
// (each row is a pure function of its file). Without `skipped`, a bad row is an InputError
// (that of the first bad row in order). With it, a bad row is replaced by the next readable
// row of its group (in group order, wrapping; a plain batch is one group), so the batch keeps
// its size and its same-subject groups, and its message is added to `skipped`; a group with
// no readable row is an InputError. Rows that could not be read (missing, corrupt, no
// landmarks) are named with their error.
// A row's ground truth for the params term: beta (N) then alpha (K) from its parameters file
// (the render schema); InputError naming the file when it cannot be read.
std::vector<float> ground_truth_shape(const std::string& params_file, const model::FaceModel& m, int64_t size);

Batch load_batch(const Manifest& m, const std::vector<size_t>& rows, const model::FaceModel& fm, const LoadOptions& o,
                 std::vector<std::string>* skipped = nullptr);

}  // namespace auface::data
