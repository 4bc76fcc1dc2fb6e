#pragma once
// Inside the codec module: the video reader (codec_av.cpp, FFmpeg's libraries) that the
// module's table (codec_oiio.cpp) hands out; io/codec.h's Api says what each does.
#include <string>

#include "io/codec.h"

namespace auface::io::codec::av {

Result video_open(const std::string& path, void** handle, VideoInfo& info);
Result video_next(void* handle, bool pixels, Image& out, VideoFrame& frame, bool& have);
void video_close(void* handle);

}  // namespace auface::io::codec::av
