#pragma once
// A tensor: a byte range of a device buffer, a shape and a dtype. Always contiguous
// (row-major, last dimension fastest); views share storage with the tensor they come from.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "error.h"
#include "vk/buffer.h"

namespace auface {

enum class DType : uint8_t { f32, f16, f64, i32, u32, i64, u64, u8 };
size_t dtype_size(DType t);
const char* dtype_name(DType t);

template <class T>
constexpr DType dtype_of();
template <>
constexpr DType dtype_of<float>() {
  return DType::f32;
}
template <>
constexpr DType dtype_of<double>() {
  return DType::f64;
}
template <>
constexpr DType dtype_of<int32_t>() {
  return DType::i32;
}
template <>
constexpr DType dtype_of<uint32_t>() {
  return DType::u32;
}
template <>
constexpr DType dtype_of<int64_t>() {
  return DType::i64;
}
template <>
constexpr DType dtype_of<uint64_t>() {
  return DType::u64;
}
template <>
constexpr DType dtype_of<uint8_t>() {
  return DType::u8;
}

using Shape = std::vector<int64_t>;
std::string shape_str(const Shape& s);
int64_t shape_numel(const Shape& s);  // throws on negative dimensions or overflow

class Tensor {
 public:
  Tensor() = default;
  static Tensor empty(vk::Context& ctx, Shape shape, DType dtype, std::string name);
  static Tensor empty(vk::Arena& arena, Shape shape, DType dtype, std::string name);
  // Wraps existing memory; the view must hold at least numel * dtype_size bytes.
  static Tensor wrap(vk::BufferView view, Shape shape, DType dtype, std::string name);
  template <class T>
  static Tensor from(vk::Context& ctx, std::span<const T> data, Shape shape, std::string name) {
    Tensor t = empty(ctx, std::move(shape), dtype_of<T>(), std::move(name));
    t.upload(data);
    return t;
  }

  bool defined() const { return view_.valid(); }
  const Shape& shape() const { return shape_; }
  size_t rank() const { return shape_.size(); }
  int64_t dim(int i) const;  // negative counts from the end
  int64_t numel() const { return numel_; }
  uint64_t nbytes() const { return static_cast<uint64_t>(numel_) * dtype_size(dtype_); }
  DType dtype() const { return dtype_; }
  const std::string& name() const { return name_; }
  const vk::BufferView& view() const { return view_; }
  operator const vk::BufferView&() const { return view_; }  // bind a tensor where a buffer is expected
  std::string describe() const;                             // "'name' f32[2, 3]"

  // Rows [begin, end) of dimension 0.
  Tensor slice(int64_t begin, int64_t end) const;
  // Same elements, new shape (one dimension may be -1).
  Tensor reshape(Shape shape) const;
  // `shape`-sized run of elements starting at flat element `element_offset`.
  Tensor view(int64_t element_offset, Shape shape, std::string name = {}) const;

  template <class T>
  void upload(std::span<const T> data) {
    check_host<T>(data.size(), "upload");
    view_.buffer->upload(data.data(), nbytes(), view_.offset);
  }
  template <class T>
  void upload(const std::vector<T>& data) {
    upload(std::span<const T>(data));
  }
  template <class T>
  std::vector<T> download() const {
    std::vector<T> out(static_cast<size_t>(numel_));
    check_host<T>(out.size(), "download");
    view_.buffer->download(out.data(), nbytes(), view_.offset);
    return out;
  }
  template <class T>
  void fill(T value) {
    upload(std::vector<T>(static_cast<size_t>(numel_), value));
  }

  // Throws InputError unless dtype matches and each dimension equals `shape` (-1 = any).
  void expect(const Shape& shape, DType dtype) const;

 private:
  template <class T>
  void check_host(size_t n, const char* what) const {
    if (!defined()) throw Error(std::string(what) + " into an undefined tensor");
    if (dtype_of<T>() != dtype_)
      throw Error(std::string(what) + " of " + dtype_name(dtype_of<T>()) + " data to tensor " + describe());
    if (n != static_cast<size_t>(numel_))
      throw Error(std::string(what) + " of " + std::to_string(n) + " elements to tensor " + describe() + " (" +
                  std::to_string(numel_) + " elements)");
  }
  vk::BufferView view_;
  Shape shape_;
  int64_t numel_ = 0;
  DType dtype_ = DType::f32;
  std::string name_;
};

}  // namespace auface
