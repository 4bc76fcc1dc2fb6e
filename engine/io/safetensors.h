#pragma once
// safetensors files (the format of Hugging Face's safetensors library): an 8-byte
// little-endian header length, a JSON header {name: {"dtype", "shape", "data_offsets":
// [begin, end)}, "__metadata__": {string: string}}, then the raw little-endian tensor bytes.
// Inspectable with any JSON tool; PyTorch weights convert with a few lines of Python
// (tools/torch_to_safetensors.py).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "tensor.h"

namespace auface::io {

struct StTensor {
  std::string dtype;  // "F32", "F64", "F16", "I64", "I32", "U8", ...
  Shape shape;        // may be empty (a scalar)
  std::vector<uint8_t> data;
};

struct SafeTensors {
  std::map<std::string, StTensor> tensors;
  std::map<std::string, std::string> metadata;

  // The tensor `name` as f32 values, checked against `shape`: InputError naming the file,
  // the tensor and what was expected when it is missing, mis-shaped or of another dtype.
  std::vector<float> f32(const std::string& name, const Shape& shape) const;
  bool has(const std::string& name) const { return tensors.count(name) != 0; }
  std::string source;  // the file it was read from (for messages)
};

size_t st_dtype_size(const std::string& dtype);  // 0 for an unknown dtype
StTensor st_f32(const std::vector<float>& v, Shape shape);
StTensor st_i64(int64_t value);  // a scalar

// Writes to a temporary file beside `path`, then renames it into place: a failure never
// leaves a partial file. Tensors are stored in name order, 8-byte aligned.
void write_safetensors(const std::string& path, const SafeTensors& st);
// Validates everything (header size, JSON, dtypes, shapes vs byte ranges, bounds, overlaps).
SafeTensors read_safetensors(const std::string& path);

}  // namespace auface::io
