#include "io/video.h"

#include <OpenImageIO/imageio.h>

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

Image to_rgb(const std::vector<float>& raw, int w, int h, int nch) {
  Image img;
  img.width = w, img.height = h, img.channels = 3;
  img.pixels.resize(size_t(w) * size_t(h) * 3);
  for (size_t i = 0; i < size_t(w) * size_t(h); ++i)
    for (int c = 0; c < 3; ++c)
      img.pixels[3 * i + size_t(c)] = std::clamp(raw[i * size_t(nch) + size_t(nch >= 3 ? c : 0)], 0.0f, 1.0f);
  return img;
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

struct VideoReader::Open {
  std::unique_ptr<OIIO::ImageInput> in;
};

VideoReader::VideoReader(const std::string& path) : path_(path), in_(std::make_unique<Open>()) {
  if (!io::is_file(path)) throw InputError("cannot open video '" + path + "': no such file");
  in_->in = OIIO::ImageInput::open(path);
  if (!in_->in)
    throw InputError("cannot read video '" + path + "': " + OIIO::geterror() +
                     " (not a video, corrupt, or a codec FFmpeg lacks; or extract frames into a folder)");
}

VideoReader::~VideoReader() {
  if (in_ && in_->in) in_->in->close();
}

bool VideoReader::read(int index, Image& out) {
  OIIO::ImageInput& in = *in_->in;
  if (index < 0 || !in.seek_subimage(index, 0)) return false;
  const OIIO::ImageSpec spec = in.spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) return false;
  std::vector<float> raw(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
  if (!in.read_image(index, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, raw.data()))
    throw InputError("decoding frame " + std::to_string(index) + " of video '" + path_ + "' failed: " + in.geterror());
  out = to_rgb(raw, spec.width, spec.height, spec.nchannels);
  return true;
}

}  // namespace auface::io
