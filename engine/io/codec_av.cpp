// The codec module's video reader (io/codec.h): FFmpeg's own libraries, decoding forward
// from the start of the file. Every packet of the video stream is decoded in order and the
// decoder drained at the end (B-frames come out late), so every frame of an ordinary file is
// read; a packet the decoder refuses, or a frame it could only conceal, becomes a failed frame
// in its place in presentation order, and decoding goes on. The pictures come out upright
// (the stream's display matrix: phone videos) as RGB in [0, 1] through 16 bits a channel (so
// 10-bit video keeps its precision), with the stream's own colour matrix and range.
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/display.h>
#include <libavutil/imgutils.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include "io/codec.h"
#include "io/codec_video.h"

namespace auface::io::codec {

namespace {

Result input_error(std::string m) { return {Status::InputError, std::move(m)}; }

std::string av_message(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

// FFmpeg's own log lines (e.g. "error while decoding MB 12 7") are not printed: the reader
// reports what failed per frame. The last error-level line of this thread is kept to say why.
thread_local std::string last_log;
void log_callback(void*, int level, const char* fmt, va_list args) {
  if (level > AV_LOG_ERROR) return;
  char buf[512];
  std::vsnprintf(buf, sizeof buf, fmt, args);
  std::string line(buf);
  while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
  if (!line.empty()) last_log = line;
}
std::once_flag log_set;

inline constexpr int kMaxErrorsInARow = 256;

// One event in presentation order: a decoded picture or a frame that failed.
struct FrameFree {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct Event {
  double timestamp = 0;
  bool ok = true;
  std::string problem;
  std::unique_ptr<AVFrame, FrameFree> picture;  // ok: the decoded frame (converted when handed out)
};

struct Reader {
  std::string path;
  AVFormatContext* format = nullptr;
  AVCodecContext* decoder = nullptr;
  SwsContext* scaler = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  int stream = -1;
  AVRational time_base{1, 1};
  int64_t start = 0;       // the stream's first timestamp (its frames' times count from it)
  double frame_dt = 0.04;  // 1 / the average frame rate: the time of a frame with no timestamp
  int rotation = 0;        // degrees clockwise
  int64_t declared = 0;    // the container's frame count (0: not given)
  int64_t emitted = 0;     // events handed out
  double last_time = -1;   // of the last event
  bool draining = false, finished = false;
  int errors_in_a_row = 0;     // failures from the decoder with no frame between them
  std::string read_problem;    // why the demuxer stopped early, if it did
  std::deque<Event> failed;    // failures not handed out yet (a later picture may come first)
  std::deque<Event> pictures;  // decoded, not handed out yet

  ~Reader() {
    sws_freeContext(scaler);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&decoder);
    avformat_close_input(&format);
  }

  double seconds(int64_t ts) const {
    if (ts == AV_NOPTS_VALUE) return last_time < 0 ? 0.0 : last_time + frame_dt;
    return std::max(0.0, double(ts - start) * av_q2d(time_base));
  }
};

int clockwise_rotation(const AVStream* st) {
  const uint8_t* matrix = av_stream_get_side_data(st, AV_PKT_DATA_DISPLAYMATRIX, nullptr);
  if (!matrix) return 0;
  const double ccw = av_display_rotation_get(reinterpret_cast<const int32_t*>(matrix));
  if (!std::isfinite(ccw)) return 0;
  int cw = int(std::lround(-ccw / 90.0)) * 90 % 360;
  return cw < 0 ? cw + 360 : cw;
}

// The picture turned `cw` degrees clockwise (0, 90, 180, 270).
Image rotated(Image in, int cw) {
  if (cw == 0) return in;
  const int64_t w = in.width, h = in.height;
  Image out;
  out.channels = 3;
  out.width = cw == 180 ? w : h;
  out.height = cw == 180 ? h : w;
  out.pixels.resize(in.pixels.size());
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      int64_t u = x, v = y;                // where (x, y) goes
      if (cw == 90) u = h - 1 - y, v = x;  // clockwise: the left column becomes the top row
      if (cw == 180) u = w - 1 - x, v = h - 1 - y;
      if (cw == 270) u = y, v = w - 1 - x;
      std::copy_n(&in.pixels[size_t((y * w + x) * 3)], 3, &out.pixels[size_t((v * out.width + u) * 3)]);
    }
  return out;
}

bool full_range(const AVFrame* f) {
  if (f->color_range == AVCOL_RANGE_JPEG) return true;
  switch (f->format) {
    case AV_PIX_FMT_YUVJ420P:
    case AV_PIX_FMT_YUVJ422P:
    case AV_PIX_FMT_YUVJ444P:
    case AV_PIX_FMT_YUVJ440P:
    case AV_PIX_FMT_YUVJ411P: return true;
    default: return false;
  }
}

// The decoded frame as an upright RGB picture in [0, 1].
Result convert(Reader& r, const AVFrame* f, Image& out) {
  r.scaler = sws_getCachedContext(r.scaler, f->width, f->height, AVPixelFormat(f->format), f->width, f->height,
                                  AV_PIX_FMT_RGB48LE, SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT, nullptr,
                                  nullptr, nullptr);
  if (!r.scaler)
    return input_error(
        std::string("video '") + r.path + "': cannot convert its pixel format " +
        (av_get_pix_fmt_name(AVPixelFormat(f->format)) ? av_get_pix_fmt_name(AVPixelFormat(f->format)) : "unknown"));
  // The stream's colour matrix (BT.601 when it says none, as FFmpeg assumes) and range; the
  // call fails harmlessly for RGB sources, which have neither.
  sws_setColorspaceDetails(r.scaler, sws_getCoefficients(int(f->colorspace)), full_range(f) ? 1 : 0,
                           sws_getCoefficients(SWS_CS_DEFAULT), 1, 0, 1 << 16, 1 << 16);
  const int64_t w = f->width, h = f->height;
  std::vector<uint16_t> rgb(size_t(w * h * 3));
  uint8_t* planes[4] = {reinterpret_cast<uint8_t*>(rgb.data()), nullptr, nullptr, nullptr};
  int strides[4] = {int(w * 6), 0, 0, 0};
  sws_scale(r.scaler, f->data, f->linesize, 0, int(h), planes, strides);
  Image img;
  img.width = w, img.height = h, img.channels = 3;
  img.pixels.resize(rgb.size());
  for (size_t i = 0; i < rgb.size(); ++i) img.pixels[i] = float(rgb[i]) * (1.0f / 65535.0f);
  out = rotated(std::move(img), r.rotation);
  return {};
}

// A decoded frame into the queue.
void receive(Reader& r) {
  Event e;
  e.timestamp =
      r.seconds(r.frame->best_effort_timestamp != AV_NOPTS_VALUE ? r.frame->best_effort_timestamp : r.frame->pts);
  if (r.frame->decode_error_flags || (r.frame->flags & AV_FRAME_FLAG_CORRUPT)) {
    e.ok = false;
    e.problem = "the decoder could only conceal damaged data" + (last_log.empty() ? "" : " (" + last_log + ")");
  } else if (int64_t(r.frame->width) * r.frame->height > kMaxImagePixels || r.frame->width > kMaxImageSide ||
             r.frame->height > kMaxImageSide) {
    e.ok = false;
    e.problem = "the frame is " + std::to_string(r.frame->width) + "x" + std::to_string(r.frame->height) +
                " pixels, more than auface reads";
  }
  last_log.clear();
  if (e.ok) {
    e.picture.reset(av_frame_alloc());
    if (e.picture) av_frame_move_ref(e.picture.get(), r.frame);
  }
  av_frame_unref(r.frame);
  if (e.ok && !e.picture) {
    e.ok = false;
    e.problem = "out of memory";
  }
  if (e.ok)
    r.pictures.push_back(std::move(e));
  else
    r.failed.push_back(std::move(e));
}

// Feeds the decoder until a picture is queued or the stream is done.
void advance(Reader& r) {
  while (r.pictures.empty() && !r.finished) {
    const int got = avcodec_receive_frame(r.decoder, r.frame);
    if (got == 0) {
      r.errors_in_a_row = 0;
      receive(r);
      continue;
    }
    if (got == AVERROR_EOF) {
      r.finished = true;
      break;
    }
    if (got != AVERROR(EAGAIN)) {
      // The decoder failed a frame it had taken: a failure at the time after the last one.
      // A decoder that fails on and on without taking input ends the stream, not the run.
      if (++r.errors_in_a_row > kMaxErrorsInARow) {
        r.read_problem = "the decoder keeps failing: " + av_message(got);
        r.finished = true;
        break;
      }
      Event e;
      e.ok = false;
      e.timestamp = r.seconds(AV_NOPTS_VALUE);
      e.problem = av_message(got) + (last_log.empty() ? "" : " (" + last_log + ")");
      last_log.clear();
      r.failed.push_back(std::move(e));
      continue;
    }
    if (r.draining) {  // EAGAIN while draining cannot happen; stop rather than spin
      r.finished = true;
      break;
    }
    // The decoder wants input: the next packet of our stream, or the end.
    const int read = av_read_frame(r.format, r.packet);
    if (read < 0) {
      if (read != AVERROR_EOF) r.read_problem = av_message(read);
      r.draining = true;
      avcodec_send_packet(r.decoder, nullptr);
      continue;
    }
    if (r.packet->stream_index != r.stream) {
      av_packet_unref(r.packet);
      continue;
    }
    const int sent = avcodec_send_packet(r.decoder, r.packet);
    if (sent < 0 && sent != AVERROR(EAGAIN)) {
      Event e;
      e.ok = false;
      e.timestamp = r.seconds(r.packet->pts != AV_NOPTS_VALUE ? r.packet->pts : r.packet->dts);
      e.problem =
          "its packet could not be decoded: " + av_message(sent) + (last_log.empty() ? "" : " (" + last_log + ")");
      last_log.clear();
      r.failed.push_back(std::move(e));
    }
    av_packet_unref(r.packet);
  }
}

}  // namespace

namespace av {

Result video_open(const std::string& path, void** handle, VideoInfo& info) {
  std::call_once(log_set, [] { av_log_set_callback(log_callback); });
  auto r = std::make_unique<Reader>();
  r->path = path;
  const std::string what = "cannot read video '" + path + "': ";
  const std::string fix = " (not a video, corrupt, or a codec FFmpeg lacks; or extract frames into a folder)";
  last_log.clear();
  if (int e = avformat_open_input(&r->format, path.c_str(), nullptr, nullptr); e < 0)
    return input_error(what + av_message(e) + fix);
  if (int e = avformat_find_stream_info(r->format, nullptr); e < 0) return input_error(what + av_message(e) + fix);
  const AVCodec* codec = nullptr;
  r->stream = av_find_best_stream(r->format, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  if (r->stream < 0 || !codec)
    return input_error(
        what +
        (r->stream == AVERROR_DECODER_NOT_FOUND ? "FFmpeg has no decoder for its video" : "it holds no video stream") +
        fix);
  const AVStream* st = r->format->streams[r->stream];
  const AVCodecParameters* par = st->codecpar;
  // Bounded before anything is decoded: a small file can declare huge frames.
  if (par->width <= 0 || par->height <= 0) return input_error(what + "its video stream has no frame size" + fix);
  if (par->width > kMaxImageSide || par->height > kMaxImageSide || int64_t(par->width) * par->height > kMaxImagePixels)
    return input_error("video '" + path + "' has " + std::to_string(par->width) + "x" + std::to_string(par->height) +
                       " frames, more than auface reads (" + std::to_string(kMaxImageSide) + " a side, " +
                       std::to_string(kMaxImagePixels / 1000000) +
                       " megapixels): downscale it first, e.g. `ffmpeg -i IN -vf scale=iw/4:-2 OUT.mp4`");
  r->decoder = avcodec_alloc_context3(codec);
  r->packet = av_packet_alloc();
  r->frame = av_frame_alloc();
  if (!r->decoder || !r->packet || !r->frame) return {Status::Error, what + "out of memory"};
  if (int e = avcodec_parameters_to_context(r->decoder, par); e < 0) return input_error(what + av_message(e) + fix);
  r->decoder->max_pixels = kMaxImagePixels;
  // One thread: frame threading would report a failed packet a few frames late, at a
  // position that varies from run to run, and frames are numbered in order of their events
  // (a second pass must number them alike). Decoding is a small part of a frame's work.
  r->decoder->thread_count = 1;
  r->decoder->pkt_timebase = st->time_base;
  if (int e = avcodec_open2(r->decoder, codec, nullptr); e < 0) return input_error(what + av_message(e) + fix);
  r->time_base = st->time_base;
  r->start = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
  const AVRational rate = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
  info.fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
  if (info.fps > 0) r->frame_dt = 1.0 / info.fps;
  r->rotation = clockwise_rotation(st);
  r->declared = st->nb_frames > 0 ? st->nb_frames : 0;
  info.rotation = r->rotation;
  info.frames = r->declared;
  info.width = r->rotation % 180 ? par->height : par->width;
  info.height = r->rotation % 180 ? par->width : par->height;
  info.duration = st->duration != AV_NOPTS_VALUE ? double(st->duration) * av_q2d(st->time_base)
                  : r->format->duration > 0      ? double(r->format->duration) / AV_TIME_BASE
                                                 : 0.0;
  info.codec = codec->name;
  *handle = r.release();
  return {};
}

Result video_next(void* handle, bool pixels, Image& out, VideoFrame& frame, bool& have) {
  Reader& r = *static_cast<Reader*>(handle);
  have = false;
  advance(r);
  // A failure earlier than the next picture goes first (or any, once the pictures are done).
  Event e;
  const bool failure_first =
      !r.failed.empty() && (r.pictures.empty() || r.failed.front().timestamp < r.pictures.front().timestamp);
  if (failure_first) {
    e = std::move(r.failed.front());
    r.failed.pop_front();
  } else if (!r.pictures.empty()) {
    e = std::move(r.pictures.front());
    r.pictures.pop_front();
  } else if (r.declared > r.emitted || !r.read_problem.empty()) {
    // The file ended before the frames its header declares, or the demuxer stopped on an
    // error: one failure says so (what came before it is used).
    e.ok = false;
    e.timestamp = r.seconds(AV_NOPTS_VALUE);
    e.problem = "the file ends after " + std::to_string(r.emitted) + " frames" +
                (r.declared > r.emitted ? " of the " + std::to_string(r.declared) + " its header declares" : "") +
                (r.read_problem.empty() ? "" : " (" + r.read_problem + ")") + ": truncated or damaged";
    r.declared = 0;
    r.read_problem.clear();
  } else {
    return {};
  }
  ++r.emitted;
  r.last_time = e.timestamp;
  frame.timestamp = e.timestamp;
  frame.ok = e.ok;
  frame.problem = e.problem;
  out = Image{};
  have = true;
  if (pixels && e.picture) return convert(r, e.picture.get(), out);
  return {};
}

void video_close(void* handle) { delete static_cast<Reader*>(handle); }

}  // namespace av

}  // namespace auface::io::codec
