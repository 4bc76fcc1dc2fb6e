#pragma once
// Writing an output file without ever leaving a partial one: write a temporary file beside
// it (same folder, same extension), then rename it into place. Every writer of user-visible
// files (images, meshes, landmarks, models, checkpoints, JSON) goes through these.
#include <filesystem>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <ostream>
#include <string>

namespace auface::io {

// ".tmp.<pid>.<name>" in the folder of `path` (the extension is kept for format sniffers).
std::string temp_path_for(const std::string& path);
// Renames `tmp` over `path`; on failure removes `tmp` and throws Error naming `path`.
void replace_file(const std::string& tmp, const std::string& path);

struct AtomicWrite {
  bool binary = false;
};
// Runs `body` on a stream to the temporary file, then replace_file(). If the file cannot be
// opened, the stream fails or `body` throws, the temporary file is removed and `path` is
// left as it was. The exit-status rule of every writer: a destination that cannot be created
// (no such folder, not writable, a folder in the way) is the user's to fix: InputError (2);
// a write that starts and then fails (disk full, I/O error) is a runtime failure: Error (1).
void write_atomically(const std::string& path, const std::function<void(std::ostream&)>& body, AtomicWrite how = {});

// Reading a user's text file whole, bounded: a regular file (not a device, FIFO or folder:
// `--landmarks /dev/zero` would read forever) of at most max_bytes, else InputError naming the
// file, what it should be (`what`, e.g. "landmark file") and the limit.
std::string read_text_file(const std::string& path, int64_t max_bytes, const std::string& what);
inline constexpr int64_t kMaxSmallText = int64_t(16) << 20;  // landmarks, params, priors, configs: 16 MiB
inline constexpr int64_t kMaxLargeText = int64_t(2) << 30;   // meshes, manifests, tables: 2 GiB

// InputError unless `path` is a regular file (or a link to one): "cannot open <what> '<path>':
// no such file", or that it is a folder, device or pipe. Every reader calls it first: a
// device (/dev/zero) or a pipe would be read without end.
void require_regular_file(const std::string& path, const std::string& what);

// Creates the folder `path` (and its parents) for `what` (e.g. "the run"); InputError naming
// it and the reason (a file in the way, not writable) instead of a raw filesystem_error.
void make_folder(const std::filesystem::path& path, const std::string& what);

// A JSON file through read_text_file (kMaxSmallText); InputError naming it when not valid JSON.
nlohmann::json read_json_file(const std::string& path, const std::string& what);

// Questions about a user's path that never throw (std::filesystem's throwing forms do, on a
// name too long for the system or a folder that cannot be searched): a question that cannot
// be answered is "no", and the caller's "not found" message names the path.
bool path_exists(const std::filesystem::path& path);
bool is_file(const std::filesystem::path& path);  // a regular file (or a link to one)
bool is_folder(const std::filesystem::path& path);

// A JSON document, indented by 2, with a final newline, through write_atomically().
void write_json(const std::string& path, const nlohmann::json& j, AtomicWrite how = {});

}  // namespace auface::io
