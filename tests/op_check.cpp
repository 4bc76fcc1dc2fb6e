#include "op_check.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace auface::test {

size_t expect_gradient(const char* name, std::vector<double> x, const std::vector<double>& grad,
                       const std::function<double(const std::vector<double>&)>& f, const Fd& o) {
  if (x.size() != grad.size()) {
    ADD_FAILURE() << name << ": gradient has " << grad.size() << " values for " << x.size() << " inputs";
    return 0;
  }
  const size_t stride = o.stride ? o.stride : std::max<size_t>(1, x.size() / 40);
  size_t nonzero = 0;
  for (size_t i = o.first; i < x.size(); i += stride) {
    if (o.skip && o.skip(i)) continue;
    const double x0 = x[i];
    x[i] = x0 + o.h;
    const double up = f(x);
    x[i] = x0 - o.h;
    const double down = f(x);
    x[i] = x0;
    const double fd = (up - down) / (2 * o.h);
    if (!(std::abs(grad[i] - fd) <= o.tol * (1 + std::abs(fd)))) {
      ADD_FAILURE() << name << "[" << i << "]: gradient " << grad[i] << ", central difference " << fd;
      return nonzero;
    }
    nonzero += fd != 0;
  }
  return nonzero;
}

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) s += a[i] * b[i];
  return s;
}

void expect_same_bits(const char* name, const std::vector<float>& a, const std::vector<float>& b) {
  ASSERT_EQ(a.size(), b.size()) << name;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) {
      ADD_FAILURE() << name << "[" << i << "] differs between runs: " << a[i] << " vs " << b[i];
      return;
    }
}

void expect_rerun_identical(vk::Recorder& rec, std::initializer_list<const Tensor*> outputs) {
  std::vector<std::vector<float>> first;
  for (const Tensor* t : outputs) first.push_back(t->download<float>());
  rec.run();
  size_t i = 0;
  for (const Tensor* t : outputs) expect_same_bits(t->name().c_str(), first[i++], t->download<float>());
}

}  // namespace auface::test
