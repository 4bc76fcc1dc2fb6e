#pragma once
// A batch of training images as the objective and the network read them: what the dataset
// loader (data/dataset.h) produces and the training step (train/train_step.h) uploads.
#include <string>
#include <vector>

#include "io/image.h"

namespace auface::data {

// A batch as the objective and the network read it (crops of the network's input size).
struct Batch {
  std::vector<io::Image> images;                    // RGB in [0, 1], size x size
  std::vector<std::vector<float>> landmarks;        // 68 x 2 pixels in the crop
  std::vector<std::vector<float>> input_landmarks;  // the network's landmark input ({} = landmarks)
  std::vector<std::vector<float>> masks;            // size x size skin masks ({} = all ones)
  std::vector<std::vector<float>> au_labels;        // K per image: 0, 1, other = not coded ({} = none)
  std::vector<std::vector<float>> shapes;           // ground truth beta (N) then alpha (K) ({} = none: no params term)
  std::vector<std::string> skipped;                 // rows replaced because they could not be read
};

}  // namespace auface::data
