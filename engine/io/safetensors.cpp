#include "io/safetensors.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

size_t st_dtype_size(const std::string& d) {
  static const std::map<std::string, size_t> sizes = {{"F64", 8}, {"F32", 4}, {"F16", 2}, {"BF16", 2}, {"I64", 8},
                                                      {"I32", 4}, {"I16", 2}, {"I8", 1},  {"U8", 1},   {"BOOL", 1}};
  auto it = sizes.find(d);
  return it == sizes.end() ? 0 : it->second;
}

StTensor st_f32(const std::vector<float>& v, Shape shape) {
  if (shape_numel(shape) != int64_t(v.size()))
    throw Error("st_f32: " + std::to_string(v.size()) + " values for shape " + shape_str(shape));
  StTensor t{"F32", std::move(shape), std::vector<uint8_t>(v.size() * 4)};
  std::memcpy(t.data.data(), v.data(), t.data.size());
  return t;
}

StTensor st_i64(int64_t value) {
  StTensor t{"I64", {}, std::vector<uint8_t>(8)};
  std::memcpy(t.data.data(), &value, 8);
  return t;
}

std::vector<float> SafeTensors::f32(const std::string& name, const Shape& shape) const {
  auto it = tensors.find(name);
  if (it == tensors.end())
    throw InputError(source + ": tensor '" + name + "' " + shape_str(shape) +
                     " is missing (is this a checkpoint of the same network?)");
  const StTensor& t = it->second;
  if (t.shape != shape)
    throw InputError(source + ": tensor '" + name + "' has shape " + shape_str(t.shape) + ", the network needs " +
                     shape_str(shape));
  if (t.dtype != "F32") throw InputError(source + ": tensor '" + name + "' is " + t.dtype + ", F32 is needed");
  std::vector<float> v(t.data.size() / 4);
  std::memcpy(v.data(), t.data.data(), t.data.size());
  return v;
}

void write_safetensors(const std::string& path, const SafeTensors& st) {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!st.metadata.empty()) header["__metadata__"] = st.metadata;
  uint64_t offset = 0;
  for (const auto& [name, t] : st.tensors) {
    if (name == "__metadata__") throw Error("safetensors: '__metadata__' cannot name a tensor");
    const size_t es = st_dtype_size(t.dtype);
    if (es == 0) throw Error("safetensors: tensor '" + name + "' has unknown dtype " + t.dtype);
    if (uint64_t(shape_numel(t.shape)) * es != t.data.size())
      throw Error("safetensors: tensor '" + name + "' holds " + std::to_string(t.data.size()) + " bytes for " +
                  t.dtype + shape_str(t.shape));
    header[name] = {{"dtype", t.dtype}, {"shape", t.shape}, {"data_offsets", {offset, offset + t.data.size()}}};
    offset += t.data.size();
  }
  std::string h = header.dump();
  h.resize((h.size() + 7) / 8 * 8, ' ');  // the data starts 8-byte aligned
  write_atomically(
      path,
      [&](std::ostream& f) {
        const uint64_t n = h.size();
        uint8_t le[8];
        for (int i = 0; i < 8; ++i) le[i] = uint8_t(n >> (8 * i));
        f.write(reinterpret_cast<const char*>(le), 8);
        f.write(h.data(), std::streamsize(h.size()));
        for (const auto& [name, t] : st.tensors)
          f.write(reinterpret_cast<const char*>(t.data.data()), std::streamsize(t.data.size()));
      },
      AtomicWrite{true});
}

SafeTensors read_safetensors(const std::string& path) {
  require_regular_file(path, "safetensors file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open '" + path + "': no such file or not readable");
  f.seekg(0, std::ios::end);
  const uint64_t size = uint64_t(f.tellg());
  f.seekg(0);
  auto bad = [&](const std::string& why) { return InputError(path + ": not a valid safetensors file: " + why); };
  if (size < 8) throw bad("shorter than its 8-byte header length");
  uint8_t le[8];
  f.read(reinterpret_cast<char*>(le), 8);
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= uint64_t(le[i]) << (8 * i);
  if (n > size - 8 || n > (uint64_t(100) << 20)) throw bad("header length " + std::to_string(n) + " exceeds the file");
  std::string h(n, '\0');
  f.read(h.data(), std::streamsize(n));
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(h);
  } catch (const std::exception& e) { throw bad(std::string("header is not JSON (") + e.what() + ")"); }
  if (!header.is_object()) throw bad("header is not a JSON object");
  const uint64_t data_size = size - 8 - n;
  SafeTensors st;
  st.source = path;
  std::vector<std::pair<uint64_t, uint64_t>> ranges;
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") {
      if (!it->is_object()) throw bad("__metadata__ is not an object");
      for (auto m = it->begin(); m != it->end(); ++m) {
        if (!m->is_string()) throw bad("metadata value '" + m.key() + "' is not a string");
        st.metadata[m.key()] = m->get<std::string>();
      }
      continue;
    }
    const auto& e = *it;
    if (!e.is_object() || !e.contains("dtype") || !e.contains("shape") || !e.contains("data_offsets") ||
        !e["dtype"].is_string() || !e["shape"].is_array() || !e["data_offsets"].is_array() ||
        e["data_offsets"].size() != 2)
      throw bad("entry '" + it.key() + "' needs dtype, shape and data_offsets [begin, end]");
    StTensor t;
    t.dtype = e["dtype"].get<std::string>();
    const size_t es = st_dtype_size(t.dtype);
    if (es == 0) throw bad("tensor '" + it.key() + "' has unknown dtype " + t.dtype);
    for (const auto& d : e["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0) throw bad("tensor '" + it.key() + "' has a bad shape");
      t.shape.push_back(d.get<int64_t>());
    }
    if (!e["data_offsets"][0].is_number_unsigned() || !e["data_offsets"][1].is_number_unsigned())
      throw bad("tensor '" + it.key() + "' has bad data_offsets");
    const uint64_t b = e["data_offsets"][0].get<uint64_t>(), en = e["data_offsets"][1].get<uint64_t>();
    if (b > en || en > data_size) throw bad("tensor '" + it.key() + "' lies outside the file (truncated?)");
    if (en - b != uint64_t(shape_numel(t.shape)) * es)
      throw bad("tensor '" + it.key() + "' has " + std::to_string(en - b) + " bytes for " + t.dtype +
                shape_str(t.shape));
    ranges.emplace_back(b, en);
    t.data.resize(en - b);
    f.seekg(std::streamoff(8 + n + b));
    f.read(reinterpret_cast<char*>(t.data.data()), std::streamsize(t.data.size()));
    if (!f) throw bad("reading tensor '" + it.key() + "' failed");
    st.tensors[it.key()] = std::move(t);
  }
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second) throw bad("two tensors overlap in the data section");
  return st;
}

}  // namespace auface::io
