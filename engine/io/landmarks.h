#pragma once
// 2D landmark files: iBUG .pts ("version: 1", "n_points: 68", "{", x y lines, "}") and plain
// text with one "x y" pair per line. Pixels, origin at the image's top-left corner.
#include <string>
#include <vector>

namespace auface::io {

// [n, 2]; InputError naming the file and line on malformed input or a count other than `expect`.
std::vector<float> read_landmarks(const std::string& path, int expect = 68);
void write_pts(const std::string& path, const std::vector<float>& xy);  // temporary file, then rename

}  // namespace auface::io
