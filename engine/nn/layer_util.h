#pragma once
// Helpers the layer files of nn/ share (included by their .cpp files only, not part of nn's
// interface).
#include <cstdint>
#include <string>

#include "error.h"
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

using vk::ceil_div;

inline uint32_t u32(int64_t v) { return static_cast<uint32_t>(v); }

inline void require(const Tensor& t, const Shape& shape, const char* op, const char* what) {
  if (!t.defined()) throw Error(std::string(op) + ": tensor '" + what + "' is undefined");
  if (t.dtype() != DType::f32 || t.numel() != shape_numel(shape))
    throw InputError(std::string(op) + ": " + what + " " + t.describe() + " must be f32 with shape " +
                     shape_str(shape));
}

inline constexpr int64_t kFdivLimit = int64_t(1) << 21;  // fdiv() in common.glsl is exact below this

}  // namespace auface::nn
