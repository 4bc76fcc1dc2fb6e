#pragma once
// Running the `auface` binary from tests, as a user would.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace auface::test {

struct Proc {
  int status;
  std::string out;  // stdout and stderr together
};

inline Proc run(const std::string& cmd) {
  Proc r{-1, {}};
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline const std::string kAuface = AUFACE_BIN;

}  // namespace auface::test
