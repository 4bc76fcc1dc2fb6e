#include "io/video.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <initializer_list>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

namespace fs = std::filesystem;

namespace {
std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

bool extension_in(const std::string& path, std::initializer_list<const char*> kinds) {
  const std::string e = lower_extension(path);
  return std::any_of(kinds.begin(), kinds.end(), [&](const char* k) { return e == k; });
}

}  // namespace

void check_frame_selection(const FrameSelection& s) {
  if (s.every < 1) throw InputError("--every must be 1 or more");
  if (s.max_frames < 0) throw InputError("--max-frames must be 0 (no limit) or more");
}

bool is_video_file(const std::string& path) {
  return extension_in(path, {".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg"});
}

bool is_image_file(const std::string& path) {
  return extension_in(path, {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".exr", ".webp"});
}

std::vector<std::string> frame_files(const std::string& folder, const FrameSelection& s) {
  check_frame_selection(s);
  std::vector<std::string> all;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (std::error_code fe; !e.is_regular_file(fe) || fe) continue;
    if (is_image_file(e.path().string())) all.push_back(e.path().string());
  }
  if (ec) throw InputError("cannot list the frame folder '" + folder + "': " + ec.message());
  std::sort(all.begin(), all.end());
  std::vector<std::string> kept;
  for (size_t i = 0; i < all.size(); i += size_t(s.every)) {
    if (s.max_frames > 0 && kept.size() >= size_t(s.max_frames)) break;
    kept.push_back(all[i]);
  }
  if (kept.empty()) throw InputError("the frame folder '" + folder + "' holds no image files (.png, .jpg, .tif, ...)");
  return kept;
}

VideoReader::VideoReader(const std::string& path) : path_(path) {
  io::require_regular_file(path, "video");
  open();
}

VideoReader::~VideoReader() { close(); }

void VideoReader::open() {
  codec::check(codec::api().video_open(path_, &handle_, info_));
  position_ = 0;
}

void VideoReader::close() {
  if (handle_) codec::api().video_close(handle_);
  handle_ = nullptr;
}

bool VideoReader::next(Image& out, VideoFrame& frame, bool pixels) {
  bool have = false;
  codec::check(codec::api().video_next(handle_, pixels, out, frame, have));
  if (have) ++position_;
  return have;
}

bool VideoReader::read(int index, Image& out, VideoFrame& frame) {
  if (index < 0) return false;
  if (index < position_) {
    close();
    open();
  }
  while (position_ < index) {
    Image skipped;
    if (!next(skipped, frame, false)) return false;
  }
  return next(out, frame, true);
}

}  // namespace auface::io
