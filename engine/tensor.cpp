#include "tensor.h"

#include <limits>

#include "vk/context.h"

namespace auface {

size_t dtype_size(DType t) {
  switch (t) {
    case DType::f32:
    case DType::i32:
    case DType::u32: return 4;
    case DType::f16: return 2;
    case DType::f64:
    case DType::i64:
    case DType::u64: return 8;
    case DType::u8: return 1;
  }
  return 0;
}

const char* dtype_name(DType t) {
  switch (t) {
    case DType::f32: return "f32";
    case DType::f16: return "f16";
    case DType::f64: return "f64";
    case DType::i32: return "i32";
    case DType::u32: return "u32";
    case DType::i64: return "i64";
    case DType::u64: return "u64";
    case DType::u8: return "u8";
  }
  return "?";
}

std::string shape_str(const Shape& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

int64_t shape_numel(const Shape& s) {
  int64_t n = 1;
  for (int64_t d : s) {
    if (d < 0) throw Error("shape " + shape_str(s) + " has a negative dimension");
    if (d != 0 && n > std::numeric_limits<int64_t>::max() / d) throw Error("shape " + shape_str(s) + " is too large");
    n *= d;
  }
  return n;
}

Tensor Tensor::wrap(vk::BufferView view, Shape shape, DType dtype, std::string name) {
  Tensor t;
  t.numel_ = shape_numel(shape);
  t.shape_ = std::move(shape);
  t.dtype_ = dtype;
  t.name_ = std::move(name);
  const uint64_t need = static_cast<uint64_t>(t.numel_) * dtype_size(dtype);
  if (!view.buffer) throw Error("tensor '" + t.name_ + "': no buffer");
  if (view.size < need)
    throw Error("tensor " + t.describe() + " needs " + std::to_string(need) + " bytes; its view " + view.describe() +
                " has " + std::to_string(view.size));
  view.size = need;
  t.view_ = std::move(view);
  return t;
}

Tensor Tensor::empty(vk::Context& ctx, Shape shape, DType dtype, std::string name) {
  const uint64_t bytes = std::max<uint64_t>(4, static_cast<uint64_t>(shape_numel(shape)) * dtype_size(dtype));
  auto buf = vk::Buffer::create(ctx, bytes, vk::MemoryKind::Device, name);
  return wrap(vk::BufferView{buf, 0, bytes}, std::move(shape), dtype, std::move(name));
}

Tensor Tensor::empty(vk::Arena& arena, Shape shape, DType dtype, std::string name) {
  const uint64_t bytes = std::max<uint64_t>(4, static_cast<uint64_t>(shape_numel(shape)) * dtype_size(dtype));
  return wrap(arena.allocate(bytes, name), std::move(shape), dtype, std::move(name));
}

int64_t Tensor::dim(int i) const {
  const int r = static_cast<int>(shape_.size());
  const int k = i < 0 ? i + r : i;
  if (k < 0 || k >= r) throw Error("tensor " + describe() + " has no dimension " + std::to_string(i));
  return shape_[k];
}

std::string Tensor::describe() const { return "'" + name_ + "' " + dtype_name(dtype_) + shape_str(shape_); }

Tensor Tensor::slice(int64_t begin, int64_t end) const {
  if (shape_.empty()) throw Error("slice of scalar tensor " + describe());
  if (begin < 0 || end < begin || end > shape_[0])
    throw Error("slice [" + std::to_string(begin) + ", " + std::to_string(end) + ") is outside tensor " + describe());
  Shape s = shape_;
  s[0] = end - begin;
  const int64_t row = shape_[0] ? numel_ / shape_[0] : 0;
  return view(begin * row, std::move(s), name_ + "[" + std::to_string(begin) + ":" + std::to_string(end) + "]");
}

Tensor Tensor::reshape(Shape shape) const {
  int64_t known = 1, infer = -1;
  for (size_t i = 0; i < shape.size(); ++i) {
    if (shape[i] == -1) {
      if (infer >= 0) throw Error("reshape of " + describe() + " to " + shape_str(shape) + ": more than one -1");
      infer = static_cast<int64_t>(i);
    } else {
      known *= shape[i];
    }
  }
  if (infer >= 0 && known > 0 && numel_ % known == 0) shape[infer] = numel_ / known;
  if (shape_numel(shape) != numel_)
    throw Error("reshape of " + describe() + " to " + shape_str(shape) + ": element counts differ");
  Tensor t = *this;
  t.shape_ = std::move(shape);
  return t;
}

Tensor Tensor::view(int64_t element_offset, Shape shape, std::string name) const {
  const int64_t n = shape_numel(shape);
  if (element_offset < 0 || element_offset + n > numel_)
    throw Error("view of " + std::to_string(n) + " elements at " + std::to_string(element_offset) +
                " is outside tensor " + describe());
  const uint64_t es = dtype_size(dtype_);
  return wrap(view_.sub(static_cast<uint64_t>(element_offset) * es, static_cast<uint64_t>(n) * es), std::move(shape),
              dtype_, name.empty() ? name_ : std::move(name));
}

void Tensor::expect(const Shape& shape, DType dtype) const {
  bool ok = dtype == dtype_ && shape.size() == shape_.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || shape[i] == shape_[i];
  if (!ok)
    throw InputError("tensor '" + name_ + "': expected " + dtype_name(dtype) + shape_str(shape) + " (-1 = any), got " +
                     dtype_name(dtype_) + shape_str(shape_));
}

}  // namespace auface
