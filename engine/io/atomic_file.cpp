#include "io/atomic_file.h"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "error.h"

namespace auface::io {

namespace fs = std::filesystem;

std::string temp_path_for(const std::string& path) {
  const fs::path target(path);
  // A device or pipe is not replaced by a file (as root, /dev/full would become one).
  std::error_code ec;
  const fs::file_status st = fs::status(target, ec);
  if (!ec && fs::exists(st) && !fs::is_regular_file(st) && !fs::is_directory(st))
    throw InputError("cannot write '" + path + "': it is a device or pipe, not a file; give a file path");
  return (target.parent_path() / (".tmp." + std::to_string(::getpid()) + "." + target.filename().string())).string();
}

void replace_file(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    const std::string why = fs::is_directory(path) ? "it is a folder; give a file name" : ec.message();
    std::error_code ignored;
    fs::remove(tmp, ignored);  // (its own error code: the message must say why the rename failed)
    throw InputError("cannot replace '" + path + "': " + why);
  }
}

void write_atomically(const std::string& path, const std::function<void(std::ostream&)>& body, AtomicWrite how) {
  const std::string tmp = temp_path_for(path);
  {
    std::ofstream out(tmp, how.binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
    if (!out) throw InputError("cannot write '" + path + "': check that the folder exists and is writable");
    try {
      body(out);
      out.flush();
      out.close();  // a full disk may only show when the last buffer goes
    } catch (...) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw;
    }
    if (out.fail()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error("writing '" + path + "' failed (disk full?)");
    }
  }
  replace_file(tmp, path);
}

void write_json(const std::string& path, const nlohmann::json& j, AtomicWrite how) {
  write_atomically(
      path, [&](std::ostream& s) { s << j.dump(2) << "\n"; }, how);
}

void require_regular_file(const std::string& path, const std::string& what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError("cannot open " + what + " '" + path + "': no such file");
  if (!fs::is_regular_file(st))
    throw InputError(what + " '" + path + "' is not a regular file (a folder, device or pipe); give a file");
}

void make_folder(const std::filesystem::path& path, const std::string& what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) return;
  if (fs::exists(path, ec))
    throw InputError("cannot create the folder '" + path.string() + "' for " + what +
                     ": a file of that name is in the way; give a folder");
  fs::create_directories(path, ec);
  if (ec || !fs::is_directory(path))
    throw InputError("cannot create the folder '" + path.string() + "' for " + what + ": " +
                     (ec ? ec.message() : "unknown error") +
                     " (is the folder above it writable, is a file in the way?)");
}

std::string read_text_file(const std::string& path, int64_t max_bytes, const std::string& what) {
  namespace fs = std::filesystem;
  require_regular_file(path, what);
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw InputError("cannot read " + what + " '" + path + "': " + ec.message());
  if (int64_t(size) > max_bytes)
    throw InputError(what + " '" + path + "' is " + std::to_string(size >> 20) + " MiB, more than the " +
                     std::to_string(max_bytes >> 20) + " MiB such a file may have: is it the right file?");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + what + " '" + path + "': not readable");
  std::string text(size_t(size), '\0');
  in.read(text.data(), std::streamsize(size));
  if (in.gcount() != std::streamsize(size)) throw InputError("cannot read " + what + " '" + path + "' whole");
  return text;
}

nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  const std::string text = read_text_file(path, kMaxSmallText, what);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + " '" + path + "' is not valid JSON: " + e.what());
  }
}

bool path_exists(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec) && !ec;
}
bool is_file(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && !ec;
}
bool is_folder(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) && !ec;
}

}  // namespace auface::io
