#pragma once
// A small RAII layer over the HDF5 C API: what the model files (ours and BFM's) need.
// Errors name the file and the object; HDF5's own error printing is silenced.
#include <cstdint>
#include <string>
#include <vector>

namespace auface::h5 {

using Dims = std::vector<uint64_t>;

class File {
 public:
  static File create(const std::string& path);  // truncates
  static File open(const std::string& path);    // read-only
  File(File&& o) noexcept;
  File& operator=(File&&) = delete;
  File(const File&) = delete;
  ~File();

  const std::string& path() const { return path_; }
  bool exists(const std::string& object) const;  // "/a/b": every component
  Dims dims(const std::string& dataset) const;

  void write_f32(const std::string& dataset, const std::vector<float>& data, const Dims& dims);
  void write_u32(const std::string& dataset, const std::vector<uint32_t>& data, const Dims& dims);
  void write_i32(const std::string& dataset, const std::vector<int32_t>& data, const Dims& dims);
  void write_strings(const std::string& dataset, const std::vector<std::string>& data);
  void set_attr(const std::string& object, const std::string& name, const std::string& value);
  void set_attr(const std::string& object, const std::string& name, double value);

  // Reads with conversion to the asked type (a float64 dataset reads as float, ...).
  // `expect`, when given, must match the dataset's dims (0 = any extent).
  std::vector<float> read_f32(const std::string& dataset, Dims* dims = nullptr) const;
  std::vector<double> read_f64(const std::string& dataset, Dims* dims = nullptr) const;
  std::vector<uint32_t> read_u32(const std::string& dataset, Dims* dims = nullptr) const;
  std::vector<int32_t> read_i32(const std::string& dataset, Dims* dims = nullptr) const;
  std::vector<std::string> read_strings(const std::string& dataset) const;
  std::string attr_string(const std::string& object, const std::string& name, const std::string& fallback) const;
  double attr_number(const std::string& object, const std::string& name, double fallback) const;

 private:
  File(int64_t id, std::string path) : id_(id), path_(std::move(path)) {}
  template <class T>
  std::vector<T> read_as(const std::string& dataset, int64_t memtype, Dims* dims) const;
  void write_raw(const std::string& dataset, const void* data, const Dims& dims, int64_t filetype, int64_t memtype);
  int64_t id_ = -1;
  std::string path_;
};

}  // namespace auface::h5
