#pragma once
// Running the `auface` binary from tests, as a user would.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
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

// Headless Chromium: the page's DOM after its scripts ran, and what the browser logged.
struct Browser {
  bool found = false;
  Proc dom, log;
  // The report page's self-check (data-report-status: "ok canvases=N", "error: ...",
  // "blank: ..."); empty when the page has none.
  std::string report_status() const {
    const std::string key = "data-report-status=\"";
    const size_t at = dom.out.find(key);
    if (at == std::string::npos) return "";
    return dom.out.substr(at + key.size(), dom.out.find('"', at + key.size()) - at - key.size());
  }
};
inline Browser open_in_chromium(const std::filesystem::path& html, const std::filesystem::path& screenshot) {
  Browser b;
  std::string exe;
  for (const char* c : {"chromium", "chromium-browser", "chromium-headless-shell"})
    if (run(std::string("command -v ") + c).status == 0) {
      exe = c;
      break;
    }
  if (exe.empty()) return b;
  b.found = true;
  const std::string page = "file://" + std::filesystem::absolute(html).string();
  const std::string common =
      exe + " --headless=new --no-sandbox --disable-gpu --hide-scrollbars --virtual-time-budget=15000 ";
  b.dom = run(common + "--enable-logging=stderr --v=0 --dump-dom " + page);
  b.log = run(common + "--window-size=1200,3000 --screenshot=" + screenshot.string() + " " + page);
  return b;
}

}  // namespace auface::test
