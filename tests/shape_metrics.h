#pragma once
// Shape metrics the fit and sequence tests share.
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

namespace auface::test {

// Mean vertex distance between two shapes (x y z per vertex) after the similarity (Umeyama:
// scale, rotation, translation) that maps a onto b best: model units (ICT and the test model: cm).
inline double aligned_error(const std::vector<float>& a, const std::vector<float>& b) {
  const int64_t n = static_cast<int64_t>(a.size() / 3);
  Eigen::Matrix3Xd A(3, n), B(3, n);
  for (int64_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) A(c, i) = a[size_t(3 * i + c)], B(c, i) = b[size_t(3 * i + c)];
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, true);
  double e = 0;
  for (int64_t i = 0; i < n; ++i)
    e += ((T.topLeftCorner<3, 3>() * A.col(i) + T.topRightCorner<3, 1>()) - B.col(i)).norm();
  return e / double(n);
}

}  // namespace auface::test
