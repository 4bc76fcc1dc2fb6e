#pragma once
// Frame sequences: a video file (decoded in order by FFmpeg's libraries) or a folder of
// frames (image files sorted by name). `every` keeps one frame in K, `max_frames`
// stops after that many kept frames (0: no limit).
#include <memory>
#include <string>
#include <vector>

#include "io/codec.h"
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

// One open video (FFmpeg's libraries, in the codec module io/codec.h), read forward: next()
// hands out its frames in presentation order, numbered from 0, each with its time; a frame
// that does not decode comes out with ok false and its problem, and reading goes on.
// read(index) gets a frame by that number: by reading on, or, for one already passed, from
// the start again (a sequence fit reads its windows' frames in order after a first pass over
// all of them, so this happens once or twice a run, never per frame). InputError naming the
// file when it is no video (or its frames are larger than auface reads: io/image.h).
using VideoInfo = codec::VideoInfo;
using VideoFrame = codec::VideoFrame;
class VideoReader {
 public:
  explicit VideoReader(const std::string& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;
  const VideoInfo& info() const { return info_; }
  // The next frame (its pixels into `out` when `pixels` and it decoded); false past the last.
  bool next(Image& out, VideoFrame& frame, bool pixels = true);
  // Frame `index` (as next() numbers them); false when the video has no such frame.
  bool read(int index, Image& out, VideoFrame& frame);
  int position() const { return position_; }  // the number of the frame next() gives
  const std::string& path() const { return path_; }

 private:
  void open();
  void close();
  std::string path_;
  void* handle_ = nullptr;  // the codec module's reader
  VideoInfo info_;
  int position_ = 0;
};

}  // namespace auface::io
