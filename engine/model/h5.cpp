#include "model/h5.h"

#include <hdf5.h>

#include <cstring>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::h5 {

namespace {

struct Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  ~Handle() {
    if (id >= 0) close(id);
  }
  Handle(const Handle&) = delete;
  operator hid_t() const { return id; }
  bool ok() const { return id >= 0; }
};

void quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

hid_t link_props() {
  static hid_t lcpl = [] {
    hid_t p = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(p, 1);
    return p;
  }();
  return lcpl;
}

}  // namespace

File File::create(const std::string& path) {
  quiet();
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) throw InputError("cannot create HDF5 file '" + path + "': check that the folder exists and is writable");
  return File(id, path);
}

File File::open(const std::string& path) {
  io::require_regular_file(path, "HDF5 file");
  quiet();
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw InputError("cannot open '" + path + "': no such file or not readable");
    std::fclose(f);
    throw InputError("'" + path + "' is not an HDF5 file, or it is truncated or corrupt");
  }
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw InputError("'" + path + "' could not be opened as HDF5 (truncated or corrupt?)");
  return File(id, path);
}

File::File(File&& o) noexcept : id_(o.id_), path_(std::move(o.path_)) { o.id_ = -1; }

File::~File() {
  if (id_ >= 0) H5Fclose(id_);
}

bool File::exists(const std::string& object) const {
  if (object.empty() || object == "/") return true;
  std::string prefix;
  size_t pos = 0;
  while (pos != std::string::npos) {
    const size_t next = object.find('/', pos + 1);
    prefix = object.substr(0, next);
    if (!prefix.empty() && prefix != "/" && H5Lexists(id_, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    pos = next;
  }
  return true;
}

Dims File::dims(const std::string& dataset) const {
  if (!exists(dataset)) throw InputError("'" + path_ + "': missing dataset '" + dataset + "'");
  Handle d(H5Dopen2(id_, dataset.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.ok()) throw InputError("'" + path_ + "': '" + dataset + "' is not a dataset");
  Handle s(H5Dget_space(d), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(s);
  if (rank < 0) throw InputError("'" + path_ + "': cannot read the shape of '" + dataset + "'");
  std::vector<hsize_t> h(static_cast<size_t>(rank));
  H5Sget_simple_extent_dims(s, h.data(), nullptr);
  // A corrupt header can declare any shape: bound it before anything is allocated for it.
  // 2^27 values (512 MiB of floats) is about 4x the largest dataset of any face model (BFM's
  // full-head identity basis: 35M values); an uncompressed (contiguous) dataset must also fit
  // in the file that holds it.
  long double n = 1;
  for (hsize_t x : h) n *= static_cast<long double>(x);
  if (n > 134217728.0L)
    throw InputError("'" + path_ + "': dataset '" + dataset + "' declares " + std::to_string(static_cast<double>(n)) +
                     " values, more than any face model holds: the file is corrupt");
  Handle plist(H5Dget_create_plist(d), H5Pclose);
  Handle type(H5Dget_type(d), H5Tclose);
  hsize_t file_size = 0;
  if (plist.ok() && type.ok() && H5Pget_layout(plist) == H5D_CONTIGUOUS && H5Fget_filesize(id_, &file_size) >= 0 &&
      n * static_cast<long double>(H5Tget_size(type)) > static_cast<long double>(file_size))
    throw InputError("'" + path_ + "': dataset '" + dataset +
                     "' declares more data than the file holds: the file is "
                     "truncated or corrupt");
  return Dims(h.begin(), h.end());
}

void File::write_raw(const std::string& dataset, const void* data, const Dims& dims, int64_t filetype,
                     int64_t memtype) {
  std::vector<hsize_t> h(dims.begin(), dims.end());
  Handle s(H5Screate_simple(static_cast<int>(h.size()), h.data(), nullptr), H5Sclose);
  Handle d(H5Dcreate2(id_, dataset.c_str(), filetype, s, link_props(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!d.ok()) throw Error("'" + path_ + "': cannot create dataset '" + dataset + "'");
  if (H5Dwrite(d, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw Error("'" + path_ + "': writing dataset '" + dataset + "' failed (disk full?)");
}

static uint64_t count(const Dims& d) {
  uint64_t n = 1;
  for (auto x : d) n *= x;
  return n;
}

#define AUFACE_H5_WRITE(fn, T, FILETYPE, MEMTYPE)                                                   \
  void File::fn(const std::string& dataset, const std::vector<T>& data, const Dims& dims) {         \
    if (count(dims) != data.size())                                                                 \
      throw Error("'" + path_ + "': dataset '" + dataset + "' has " + std::to_string(data.size()) + \
                  " values for its shape");                                                         \
    write_raw(dataset, data.data(), dims, FILETYPE, MEMTYPE);                                       \
  }
AUFACE_H5_WRITE(write_f32, float, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT)
AUFACE_H5_WRITE(write_u32, uint32_t, H5T_STD_U32LE, H5T_NATIVE_UINT32)
AUFACE_H5_WRITE(write_i32, int32_t, H5T_STD_I32LE, H5T_NATIVE_INT32)
#undef AUFACE_H5_WRITE

void File::write_strings(const std::string& dataset, const std::vector<std::string>& data) {
  // Fixed-length, NUL-padded: reading them back never goes through HDF5's global heap, whose
  // variable-length string reads crash HDF5 1.10 on corrupt files (docs/reliability.md).
  size_t len = 1;
  for (auto& s : data) len = std::max(len, s.size());
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t, len);
  H5Tset_strpad(t, H5T_STR_NULLPAD);
  H5Tset_cset(t, H5T_CSET_UTF8);
  std::vector<char> buf(data.size() * len, '\0');
  for (size_t i = 0; i < data.size(); ++i) std::copy(data[i].begin(), data[i].end(), buf.begin() + i * len);
  write_raw(dataset, buf.data(), {data.size()}, t, t);
}

static hid_t open_object(hid_t file, const std::string& object) {
  return H5Oopen(file, object.empty() ? "/" : object.c_str(), H5P_DEFAULT);
}

void File::set_attr(const std::string& object, const std::string& name, const std::string& value) {
  Handle o(open_object(id_, object), H5Oclose);
  if (!o.ok()) throw Error("'" + path_ + "': no object '" + object + "' for attribute '" + name + "'");
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t, std::max<size_t>(1, value.size()));
  H5Tset_cset(t, H5T_CSET_UTF8);
  Handle s(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(o, name.c_str(), t, s, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  std::string padded = value.empty() ? std::string(1, '\0') : value;
  if (!a.ok() || H5Awrite(a, t, padded.data()) < 0)
    throw Error("'" + path_ + "': cannot write attribute '" + name + "'");
}

void File::set_attr(const std::string& object, const std::string& name, double value) {
  Handle o(open_object(id_, object), H5Oclose);
  if (!o.ok()) throw Error("'" + path_ + "': no object '" + object + "' for attribute '" + name + "'");
  Handle s(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(o, name.c_str(), H5T_IEEE_F64LE, s, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.ok() || H5Awrite(a, H5T_NATIVE_DOUBLE, &value) < 0)
    throw Error("'" + path_ + "': cannot write attribute '" + name + "'");
}

template <class T>
std::vector<T> File::read_as(const std::string& dataset, int64_t memtype, Dims* out_dims) const {
  const Dims d = dims(dataset);
  Handle ds(H5Dopen2(id_, dataset.c_str(), H5P_DEFAULT), H5Dclose);
  Handle type(H5Dget_type(ds), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_INTEGER && cls != H5T_FLOAT)
    throw InputError("'" + path_ + "': dataset '" + dataset + "' is not numeric");
  std::vector<T> v(count(d));
  if (!v.empty() && H5Dread(ds, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw InputError("'" + path_ + "': reading dataset '" + dataset + "' failed (truncated or corrupt file?)");
  if (out_dims) *out_dims = d;
  return v;
}

std::vector<float> File::read_f32(const std::string& ds, Dims* d) const {
  return read_as<float>(ds, H5T_NATIVE_FLOAT, d);
}
std::vector<double> File::read_f64(const std::string& ds, Dims* d) const {
  return read_as<double>(ds, H5T_NATIVE_DOUBLE, d);
}
std::vector<uint32_t> File::read_u32(const std::string& ds, Dims* d) const {
  return read_as<uint32_t>(ds, H5T_NATIVE_UINT32, d);
}
std::vector<int32_t> File::read_i32(const std::string& ds, Dims* d) const {
  return read_as<int32_t>(ds, H5T_NATIVE_INT32, d);
}

std::vector<std::string> File::read_strings(const std::string& dataset) const {
  const Dims d = dims(dataset);
  Handle ds(H5Dopen2(id_, dataset.c_str(), H5P_DEFAULT), H5Dclose);
  Handle type(H5Dget_type(ds), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING) throw InputError("'" + path_ + "': dataset '" + dataset + "' is not text");
  const size_t n = static_cast<size_t>(count(d));
  std::vector<std::string> out;
  // Only fixed-length strings (what write_strings writes): a variable-length one is refused
  // before HDF5 reads its global heap, where a corrupt file crashes HDF5 itself.
  if (H5Tis_variable_str(type) != 0)
    throw InputError("'" + path_ + "': dataset '" + dataset +
                     "' holds variable-length strings (written by an older "
                     "auface or another tool): re-import the model");
  const size_t len = H5Tget_size(type);
  if (len == 0 || len > (size_t(1) << 16))
    throw InputError("'" + path_ + "': dataset '" + dataset + "' has a corrupt string size");
  std::vector<char> buf(n * len);
  if (n && H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
    throw InputError("'" + path_ + "': reading '" + dataset + "' failed (truncated or corrupt file?)");
  for (size_t i = 0; i < n; ++i) out.emplace_back(buf.data() + i * len, strnlen(buf.data() + i * len, len));
  return out;
}

std::string File::attr_string(const std::string& object, const std::string& name, const std::string& fallback) const {
  if (!exists(object)) return fallback;
  Handle o(open_object(id_, object), H5Oclose);
  if (!o.ok() || H5Aexists(o, name.c_str()) <= 0) return fallback;
  Handle a(H5Aopen(o, name.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(a), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING) return fallback;
  // Fixed-length only, as set_attr writes them (see read_strings); anything else reads as absent.
  if (H5Tis_variable_str(type) != 0 || H5Tget_size(type) > (size_t(1) << 24)) return fallback;
  std::vector<char> buf(H5Tget_size(type) + 1, '\0');
  if (H5Aread(a, type, buf.data()) < 0) return fallback;
  return std::string(buf.data());
}

double File::attr_number(const std::string& object, const std::string& name, double fallback) const {
  if (!exists(object)) return fallback;
  Handle o(open_object(id_, object), H5Oclose);
  if (!o.ok() || H5Aexists(o, name.c_str()) <= 0) return fallback;
  Handle a(H5Aopen(o, name.c_str(), H5P_DEFAULT), H5Aclose);
  double v = fallback;
  if (H5Aread(a, H5T_NATIVE_DOUBLE, &v) < 0) return fallback;
  return v;
}

}  // namespace auface::h5
