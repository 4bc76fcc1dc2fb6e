#include "io/codec.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <future>
#include <mutex>
#include <vector>

#include "error.h"

namespace auface::io {

namespace fs = std::filesystem;

namespace {

// Where the module is looked for: $AUFACE_CODEC_MODULE, the build's own path, then beside
// the program and in ../engine from it (a build tree's layout).
std::vector<std::string> candidates() {
  std::vector<std::string> c;
  if (const char* env = std::getenv("AUFACE_CODEC_MODULE"); env && *env) return {env};
  c.push_back(AUFACE_CODEC_MODULE_PATH);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    c.push_back((exe.parent_path() / "libauface_codec.so").string());
    c.push_back((exe.parent_path().parent_path() / "engine" / "libauface_codec.so").string());
  }
  return c;
}

struct Loaded {
  const codec::Api* api = nullptr;
  std::string error;  // why not, when api is null
};

Loaded load() {
  std::string tried;
  for (const std::string& path : candidates()) {
    if (std::error_code ec; !fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path;
      continue;
    }
    void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h)
      return {nullptr, "cannot load the image codec module '" + path + "': " + dlerror() +
                           " (is OpenImageIO installed? Debian: libopenimageio2.4)"};
    using Entry = const codec::Api* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(h, "auface_codec_api"));
    const codec::Api* a = entry ? entry() : nullptr;
    if (!a || a->abi != codec::kAbi)
      return {nullptr, "the image codec module '" + path +
                           "' belongs to another build of auface (rebuild, or point AUFACE_CODEC_MODULE at this "
                           "build's libauface_codec.so)"};
    return {a, ""};
  }
  return {nullptr, "the image codec module libauface_codec.so was not found (looked at " + tried +
                       "): build the target auface_codec, or set AUFACE_CODEC_MODULE to its path"};
}

std::once_flag started;
std::shared_future<Loaded> loading;

const std::shared_future<Loaded>& start() {
  std::call_once(started, [] { loading = std::async(std::launch::async, load).share(); });
  return loading;
}

}  // namespace

void preload_codecs() { start(); }

void codec::check(const Result& r) {
  if (r.status == Status::InputError) throw InputError(r.message);
  if (r.status == Status::Error) throw Error(r.message);
}

const codec::Api& codec::api() {
  const Loaded& l = start().get();
  if (!l.api) throw Error(l.error);
  return *l.api;
}

}  // namespace auface::io
