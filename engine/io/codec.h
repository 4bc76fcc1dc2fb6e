#pragma once
// The OpenImageIO and FFmpeg side of auface's image and video I/O, built as its own shared module
// (libauface_codec.so) and loaded with dlopen at first use, or ahead of time on a background
// thread (io::preload_codecs()). OpenImageIO brings about 260 shared libraries (FFmpeg,
// OpenCV, GDAL, ...) whose loading and relocation take about 0.4 s: linked into the programs,
// every `auface` process paid that before main(); loaded here, a command overlaps it with
// its other start-up work (dlib's landmark model, the face model, the device).
//
// The module's functions report failures as a Status and a message (it has none of the
// engine's exception types); io/image.cpp, io/video.cpp and frontend/align.cpp throw them.
// Module and programs are built together by the same compiler, so the table passes C++ types.
#include <cstdint>
#include <string>
#include <vector>

#include "io/image.h"

namespace auface::io::codec {

inline constexpr int kAbi = 2;  // raised whenever Api changes

enum class Status { Ok, InputError, Error };
struct Result {
  Status status = Status::Ok;
  std::string message;
};

// An open video as its header tells it.
struct VideoInfo {
  int64_t width = 0, height = 0;  // of its pictures as shown (after the rotation)
  double fps = 0;                 // the average frame rate (0: not known)
  int64_t frames = 0;             // the container's frame count (0: not given)
  double duration = 0;            // seconds (0: not known)
  int rotation = 0;               // degrees clockwise the pictures are turned to stand upright
  std::string codec;
};
// One frame read: its time and whether it decoded.
struct VideoFrame {
  double timestamp = 0;  // seconds from the stream's start (its presentation time)
  bool ok = true;        // false: it could not be decoded (problem says why; no pixels)
  std::string problem;
};

struct Api {
  int abi = 0;
  // The file's pixels as RGB in [0, 1], upright by its EXIF orientation, its EXIF 35 mm focal
  // length (io::read_image_rgb's contract; `damage` as there).
  Result (*read_image_rgb)(const std::string& path, Image& out, std::string* damage);
  // img written as `tmp`, in the format of `path`'s extension (the caller renames it).
  Result (*write_image)(const std::string& path, const std::string& tmp, const Image& img, int jpeg_quality);
  Result (*encode_image)(const Image& img, const std::string& format, std::vector<unsigned char>& out);
  // dst(p) = src(M^-1 p) for the row-vector 3x3 matrix M (OpenImageIO's convention), black outside.
  Result (*warp)(const Image& src, const float M[9], int64_t width, int64_t height, const char* filter, Image& out);
  // An open video (an opaque handle; FFmpeg's libraries), its frames one after the other in
  // presentation order from the first (have = false past the last; with `pixels` false the
  // picture is not converted), closed. A frame that fails to decode is one with ok false in
  // its place, and reading goes on; so is the end of a file cut short.
  Result (*video_open)(const std::string& path, void** handle, VideoInfo& info);
  Result (*video_next)(void* handle, bool pixels, Image& out, VideoFrame& frame, bool& have);
  void (*video_close)(void* handle);
};

// A failed result as auface's exceptions (InputError or Error, by its status); nothing when Ok.
void check(const Result& r);

// The loaded module's table (loaded on first call; waits for a preload under way). Error
// naming the module and the fix when it cannot be loaded.
const Api& api();

}  // namespace auface::io::codec

namespace auface::io {
// Starts loading the codec module on a background thread (no-op once started or loaded).
void preload_codecs();
}  // namespace auface::io

// The module's entry point (dlsym name "auface_codec_api").
extern "C" const auface::io::codec::Api* auface_codec_api();
