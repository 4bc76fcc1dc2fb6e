#pragma once
// 3D AU detection (paper Sec. 4.2): from the expression coefficients alpha, the AU
// probability (Eq. 7), occurrence (p > 0.5) and intensity (alpha itself: 1 = the ICT template's
// full motion of that AU); and the metrics BP4D results are reported with.
#include <string>
#include <vector>

#include "ops/au_losses.h"

namespace auface::au {

struct Detection {
  std::vector<double> probability, intensity;
  std::vector<int> occurrence;
  std::vector<double> raw;  // alpha as fitted (= intensity without a neutral)
};
// Intensity alpha, or with a person's neutral (one value per AU; empty: none) the motion from
// it, max(0, alpha - neutral); probability (Eq. 7) and occurrence from that intensity.
Detection detect(const std::vector<float>& alpha, const ops::AuProbability& f, const std::vector<double>& neutral = {});

// A person's neutral expression from many faces of that person (OpenFace's person-specific
// normalisation, on the AU intensities): per AU the `quantile` of alpha over the faces (linear
// between order statistics), so that the AUs the face shows at rest -- and what the fit puts
// into them for the person's own features -- read 0. alphas: one vector per face, all of one
// length. InputError for no faces, unequal lengths or a quantile outside [0, 1).
std::vector<double> person_neutral(const std::vector<std::vector<float>>& alphas, double quantile);

// aus.csv, in OpenFace's column style: one row per image or frame,
//   name,face_id,frame,timestamp,success,AU01_r,...,AU01_c,...,AU01_p,...,AU01_raw,...
// (frame and timestamp, in seconds, for a video's frames, else empty; _r intensity, relative
// to the person's neutral when there is one; _c occurrence = p > 0.5; _p probability from
// Eq. 7; _raw alpha as fitted). A row with success 0 (no face, or a frame that did not
// decode) leaves the AU columns empty. Names with a comma or quote are quoted.
struct CsvKey {
  std::string name;
  int face_id = 0;
  int frame = -1;         // -1: not a video frame
  double timestamp = -1;  // seconds; -1: none
};
std::string csv_header(const std::vector<int32_t>& au_ids);
std::string csv_row(const CsvKey& key, const Detection* d, size_t aus);

struct AuScore {
  int tp = 0, fp = 0, fn = 0, tn = 0;
  double precision() const;
  double recall() const;
  double f1() const;  // 2 TP / (2 TP + FP + FN); 0 when undefined
};
// predictions and labels [frames, K]; labels other than 0/1 (e.g. 9) are excluded per entry.
// Returns K scores; average_f1() is their mean (the "Avg." column of the paper's Table 5) over
// the AUs whose F1 is defined: an AU never labelled present and never predicted (only true
// negatives) is left out rather than counted as 0.
std::vector<AuScore> score(const std::vector<int>& predictions, const std::vector<float>& labels, int64_t K);
double average_f1(const std::vector<AuScore>& s);

}  // namespace auface::au
