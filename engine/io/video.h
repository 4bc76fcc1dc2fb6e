#pragma once
// Frame sequences: a video file (OpenImageIO's FFmpeg reader: every frame is a subimage) or a
// folder of frames (image files sorted by name). `every` keeps one frame in K, `max_frames`
// stops after that many kept frames (0: no limit).
#include <memory>
#include <string>
#include <vector>

#include "io/image.h"

namespace auface::io {

struct FrameSelection {
  int every = 1;
  int max_frames = 0;
};

// InputError for --every under 1 or --max-frames under 0.
void check_frame_selection(const FrameSelection& s);

// By extension: .mp4 .mov .avi .mkv .webm .m4v .mpg .mpeg (case-insensitive).
bool is_video_file(const std::string& path);
// By extension: .png .jpg .jpeg .tif .tiff .bmp .exr .webp (case-insensitive): the stills
// that folders of frames and dataset importers take.
bool is_image_file(const std::string& path);
// The image files of a folder, sorted by name (is_image_file).
std::vector<std::string> frame_files(const std::string& folder, const FrameSelection& s);

// One open video, read frame by frame in any order (sequence fits read their windows' frames
// again after a first pass over all of them). InputError naming the file when it cannot be
// opened, or a frame that exists cannot be decoded.
class VideoReader {
 public:
  explicit VideoReader(const std::string& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;
  // Frame `index` (0-based) into `out`; false when the video has no such frame.
  bool read(int index, Image& out);
  const std::string& path() const { return path_; }

 private:
  struct Open;  // the OpenImageIO reader
  std::string path_;
  std::unique_ptr<Open> in_;
};

}  // namespace auface::io
