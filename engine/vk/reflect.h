#pragma once
// A small SPIR-V reader that pulls out what the host needs to drive a compute kernel:
// storage-buffer bindings (and whether the shader only reads or only writes each), the
// push-constant block size, and the workgroup size. The host uses it to build layouts,
// to check calls (buffer count, push-constant struct size) and to place barriers.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace auface::vk {

struct BindingInfo {
  uint32_t binding = 0;
  bool readonly = false;   // NonWritable: the shader never writes it
  bool writeonly = false;  // NonReadable
  std::string name;        // the GLSL block instance name where present
};

struct KernelLayout {
  std::vector<BindingInfo> bindings;  // sorted, dense 0..n-1 in set 0
  uint32_t push_constant_bytes = 0;
  std::array<uint32_t, 3> local_size{1, 1, 1};
  std::array<int32_t, 3> local_size_spec_id{-1, -1, -1};  // local_size_x_id etc., -1 if literal
};

// Throws auface::Error naming `kernel` if the module is malformed or uses resources the
// runtime does not support (descriptor sets other than 0, non-storage-buffer descriptors).
KernelLayout reflect_spirv(std::span<const uint32_t> words, const std::string& kernel);

}  // namespace auface::vk
