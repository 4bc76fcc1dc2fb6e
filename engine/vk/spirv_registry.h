#pragma once
// The SPIR-V of every shaders/*.comp, embedded at build time (cmake/AufaceShaders.cmake).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace auface::vk {

struct SpirvBlob {
  const char* name;  // file name without .comp
  const uint32_t* words;
  size_t word_count;
};

const std::vector<SpirvBlob>& spirv_registry();
// The words of kernel `name`; throws auface::Error listing the known kernels if absent.
std::span<const uint32_t> find_spirv(std::string_view name);
bool has_spirv(std::string_view name);

}  // namespace auface::vk
