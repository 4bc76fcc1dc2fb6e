#pragma once
// The checks every op test makes (docs/adding-an-op.md, "Tests"), written once:
//  - the double-precision reference's backward against central differences (expect_gradient),
//  - the GPU against the reference with a scale-aware tolerance (expect_close, vk_test.h),
//  - bit-identical results when the same recording runs again (expect_rerun_identical),
//  - no validation message (the VkTest fixture).
// A test file keeps only what is particular to its op: the inputs and the calls.
#include <functional>
#include <initializer_list>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::test {

struct Fd {
  double h = 1e-6;                   // central-difference step
  double tol = 1e-6;                 // |grad - fd| <= tol (1 + |fd|)
  size_t stride = 1;                 // every stride-th coordinate (0: about 40 spread over x)
  size_t first = 0;                  // starting at this one
  std::function<bool(size_t)> skip;  // coordinates with no gradient by construction
};

// Checks grad = df/dx at the coordinates `o` selects; the first mismatch fails the test and
// ends the check. Returns how many checked coordinates had a nonzero difference (so a test can
// require that the check exercised something).
size_t expect_gradient(const char* name, std::vector<double> x, const std::vector<double>& grad,
                       const std::function<double(const std::vector<double>&)>& f, const Fd& o = {});

// sum_i a_i b_i: the scalar L = <w, y> whose gradient a backward computes from gy = w.
double dot(const std::vector<double>& a, const std::vector<double>& b);

// Byte-for-byte equality of two downloads.
void expect_same_bits(const char* name, const std::vector<float>& a, const std::vector<float>& b);

// Downloads `outputs`, runs the recording again, and expects every output bit-identical.
void expect_rerun_identical(vk::Recorder& rec, std::initializer_list<const Tensor*> outputs);

}  // namespace auface::test
