#pragma once
// dlib's shape predictor read from its file's bytes in a fraction of dlib::deserialize's time
// (frontend/detect.cpp uses it). dlib decodes its portable number format (every float an
// integer mantissa and exponent) through a std::istream a few bytes per call: 0.45-0.6 s of a
// core for the 68-point model, the longest step before a photo's fit starts. This decodes the
// same format from memory, rebuilds the predictor through its public constructor (from the
// feature pixels' coordinates: anchor + delta), and checks that the constructor's encoding of
// those coordinates gives back the file's anchors and deltas bit for bit. It returns false,
// leaving `out` untouched, for anything else (another version, dlib's older text format for
// numbers, a truncated or inconsistent file, an encoding that would not round-trip): the
// caller then reads the file with dlib's own deserialize, which also words the error.
#include <string_view>

namespace dlib {
class shape_predictor;
}

namespace auface::frontend {

bool read_shape_predictor(std::string_view bytes, dlib::shape_predictor& out);

}  // namespace auface::frontend
