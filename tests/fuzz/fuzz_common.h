#pragma once
// Shared by the libFuzzer targets: every parser of auface reads from a path, so each input is
// written to a private file first (one per process, reused) and the parser run on it.
// auface::Error (an InputError naming the problem) is the expected outcome of bad input; any
// other exception escaping, a crash, a leak or a sanitizer report is a bug the fuzzer reports.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include "error.h"

namespace auface::fuzz {

inline std::string input_file(const uint8_t* data, size_t size, const std::string& extension) {
  const std::string path = "/tmp/auface_fuzz_" + std::to_string(getpid()) + extension;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return path;
}

template <typename F>
int run(const uint8_t* data, size_t size, const std::string& extension, F parse) {
  const std::string path = input_file(data, size, extension);
  try {
    parse(path);
  } catch (const auface::Error&) {
    // a clear refusal: fine
  }
  return 0;
}

}  // namespace auface::fuzz
