#pragma once
// Argument checks shared by the dense kernels' host code (elementwise, reduce, gemm).
#include <limits>
#include <string>

#include "error.h"
#include "tensor.h"

namespace auface::ops::detail {

inline void require_f32(const Tensor& t, const char* op) {
  if (!t.defined()) throw Error(std::string(op) + ": undefined tensor");
  if (t.dtype() != DType::f32) throw InputError(std::string(op) + ": tensor " + t.describe() + " must be f32");
  if (t.numel() > std::numeric_limits<uint32_t>::max() / 2)
    throw InputError(std::string(op) + ": tensor " + t.describe() + " is too large for 32-bit indexing; split it");
}

// The vec4 kernels need a multiple of 4 elements at a 16-byte aligned offset.
inline bool vec4_ok(const Tensor& t) { return t.numel() % 4 == 0 && t.view().offset % 16 == 0; }

}  // namespace auface::ops::detail
