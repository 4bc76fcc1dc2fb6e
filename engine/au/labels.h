#pragma once
// AU tables: one row per image or frame, a key column naming it, and one value per AU.
//  - Labels (BP4D's occurrence CSVs, DISFA-style or OpenFace-style tables): AU columns named
//    "AU1", "AU01", "1" or "AU01_c"; cells 0 or 1, and 9 or empty for "not coded".
//  - Predictions (auface's aus.csv or any OpenFace CSV): occurrence columns "AU01_c" (0/1);
//    else probability columns "AU01_p" thresholded; else plain AU columns as for labels (0/1,
//    or probabilities in [0, 1] thresholded). Rows with success = 0 have no prediction.
// Every cell is checked: a value outside what the column may hold is an error naming the
// file, the line and the AU.
#include <cstdint>
#include <string>
#include <vector>

#include "au/detect.h"
#include "io/csv.h"

namespace auface::au {

inline constexpr int kNotCoded = 9;

struct AuTable {
  std::string path, key_column, kind;  // kind: "occurrence", "probability" or "label"
  std::vector<int32_t> aus;            // FACS numbers, ascending
  std::vector<std::string> keys;       // [rows]
  std::vector<int> values;             // [rows, aus]: 0, 1 or kNotCoded
  std::vector<int64_t> lines;          // [rows] file lines, for messages
  int value(size_t row, size_t k) const { return values[row * aus.size() + k]; }
};

enum class Role { Labels, Predictions };
// key: the column naming the rows ("" = the first of name, frame, image, file; else the first
// column unless it is an AU column; else none, and rows are keyed by their file line).
// threshold: for probability columns.
AuTable read_au_table(const std::string& path, Role role, const std::string& key = "", double threshold = 0.5);

// How rows of two tables are paired: exact keys; file stems ("a/b/001.png" ~ "001"); or frame
// numbers (the last integer in the key: "F001_T1#12" ~ "12"). Auto: the first of exact, stem,
// frame that pairs any rows.
enum class Match { Auto, Exact, Stem, Frame };
Match match_from_name(const std::string& s);  // "auto" | "exact" | "stem" | "frame"
const char* match_name(Match m);
std::string match_key(const std::string& key, Match m);

// Per-AU scores of predictions against labels over the AUs both tables have (or `aus`, each
// of which both must have), on the label rows in `label_rows` (empty = all). An entry counts
// where the label is coded and the prediction exists; label keys must be unique.
struct Evaluation {
  std::vector<int32_t> aus;
  std::vector<AuScore> scores;  // [aus]
  double mean_f1 = 0;
  Match match = Match::Exact;  // the one used
  int64_t matched = 0, unmatched_predictions = 0, unmatched_labels = 0, no_prediction = 0;
};
Evaluation evaluate(const AuTable& predictions, const AuTable& labels, Match m, const std::vector<int32_t>& aus = {},
                    const std::vector<size_t>& label_rows = {});

}  // namespace auface::au
