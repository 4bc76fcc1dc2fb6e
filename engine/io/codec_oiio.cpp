// The codec module (io/codec.h): image files through OpenImageIO (videos: codec_av.cpp).
// Built as libauface_codec.so; nothing else in auface includes OpenImageIO or FFmpeg.
#include <OpenImageIO/Imath.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>

#include "io/codec.h"
#include "io/codec_video.h"

namespace auface::io::codec {

namespace {

Result input_error(std::string m) { return {Status::InputError, std::move(m)}; }
Result error(std::string m) { return {Status::Error, std::move(m)}; }

// Interleaved float pixels of nch channels as RGB (grey replicated, alpha dropped), clamped to [0, 1].
Image to_rgb(const std::vector<float>& raw, int w, int h, int nch) {
  Image img;
  img.width = w, img.height = h, img.channels = 3;
  img.pixels.resize(size_t(w) * size_t(h) * 3);
  for (size_t i = 0; i < size_t(w) * size_t(h); ++i)
    for (int c = 0; c < 3; ++c)
      img.pixels[3 * i + size_t(c)] = std::clamp(raw[i * size_t(nch) + size_t(nch >= 3 ? c : 0)], 0.0f, 1.0f);
  return img;
}

Result read_image_rgb(const std::string& path, Image& img, std::string* damage) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return input_error("cannot read image '" + path + "': " + OIIO::geterror() + " (not an image, or corrupt)");
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    return input_error("image '" + path + "' has no pixels");
  // Bounded before anything is allocated: the header alone can claim 100000^2 pixels.
  if (spec.width > kMaxImageSide || spec.height > kMaxImageSide ||
      int64_t(spec.width) * spec.height > kMaxImagePixels || spec.nchannels > 64)
    return input_error("image '" + path + "' is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                       " pixels, more than auface reads (" + std::to_string(kMaxImageSide) + " a side, " +
                       std::to_string(kMaxImagePixels / 1000000) +
                       " megapixels): downscale it first, e.g. "
                       "`ffmpeg -i IN -vf scale=iw/4:-1 OUT.png`");
  std::vector<float> raw(size_t(spec.width) * spec.height * spec.nchannels);
  const bool read = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, raw.data());
  // A truncated file may still decode (the rest grey): the decoder says so in its errors.
  std::string problem = in->geterror();
  if (!read || !problem.empty()) {
    if (problem.empty()) problem = "unknown error";
    // `read` false: the decoder gave up and returned nothing usable (OpenImageIO decodes a PNG
    // whole or not at all); true with errors: it decoded what it could (JPEG fills the rest
    // grey), which --allow-truncated may use.
    if (!damage || !read)
      return input_error("reading image '" + path + "' failed: " + problem +
                         " (truncated or corrupt: re-export or re-download it" +
                         (read ? "; fit, landmarks and reconstruct take --allow-truncated to use what decoded)"
                               : "; nothing of it could be decoded)"));
    *damage = "image '" + path + "' is truncated or corrupt (" + problem + "): using what decoded";
  }
  in->close();
  // EXIF orientation (cameras store portrait photos sideways and say so): turn the pixels
  // upright, so detection and every output see the photo as a viewer shows it.
  int width = spec.width, height = spec.height;
  const int orientation = spec.get_int_attribute("Orientation", 1);
  if (orientation > 1 && orientation <= 8) {
    OIIO::ImageBuf src(OIIO::ImageSpec(spec.width, spec.height, spec.nchannels, OIIO::TypeDesc::FLOAT), raw.data());
    src.specmod().attribute("Orientation", orientation);
    const OIIO::ImageBuf up = OIIO::ImageBufAlgo::reorient(src);
    if (up.has_error()) return input_error("image '" + path + "': cannot apply its EXIF orientation: " + up.geterror());
    width = up.spec().width;
    height = up.spec().height;
    std::vector<float> turned(raw.size());
    up.get_pixels(up.roi(), OIIO::TypeDesc::FLOAT, turned.data());
    raw.swap(turned);
  }
  img = to_rgb(raw, width, height, spec.nchannels);
  // A focal length is in the file's own metadata or nowhere; an implausible one (a corrupt
  // tag) is dropped rather than trusted.
  const float f35 = spec.get_float_attribute("Exif:FocalLengthIn35mmFilm", 0.0f);
  img.focal_35mm = std::isfinite(f35) && f35 >= 4 && f35 <= 2000 ? f35 : 0.0;
  return {};
}

std::vector<float> clamped(const Image& img) {
  std::vector<float> c(img.pixels.size());
  for (size_t i = 0; i < c.size(); ++i) c[i] = std::clamp(img.pixels[i], 0.0f, 1.0f);
  return c;
}

Result write_image(const std::string& path, const std::string& tmp, const Image& img, int jpeg_quality) {
  auto out = OIIO::ImageOutput::create(path);
  if (!out)
    return input_error("cannot write '" + path + "': no image format for this extension (use .png, .jpg, .tif, .exr)");
  OIIO::ImageSpec spec(int(img.width), int(img.height), int(img.channels), OIIO::TypeDesc::UINT8);
  if (jpeg_quality > 0) spec.attribute("Compression", "jpeg:" + std::to_string(std::clamp(jpeg_quality, 1, 100)));
  // zlib level 3 instead of OpenImageIO's 6: a 512 px overlay 443 -> 453 kB, the three pictures
  // of a fit 0.35 -> 0.30 s.
  spec.attribute("png:compressionLevel", 3);
  // Encoded in memory where the format can, then written with every write checked: libpng
  // does not report a full disk (a truncated PNG with success), libjpeg reports it in its own
  // words and leaves the file.
  OIIO::Filesystem::IOVecOutput vec;
  const bool in_memory = out->supports("ioproxy") && out->set_ioproxy(&vec);
  if (!out->open(in_memory ? path : tmp, spec))
    return input_error("cannot write '" + path + "': " + out->geterror() + " (does the folder exist, is it writable?)");
  bool ok = out->write_image(OIIO::TypeDesc::FLOAT, clamped(img).data());
  ok = out->close() && ok;  // close() flushes: a full disk shows here
  if (!ok) return error("writing '" + path + "' failed: " + out->geterror());
  if (in_memory) {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return input_error("cannot write '" + path + "': check that the folder exists and is writable");
    f.write(reinterpret_cast<const char*>(vec.buffer().data()), std::streamsize(vec.buffer().size()));
    f.close();
    if (f.fail()) return error("writing '" + path + "' failed (disk full?)");
  }
  return {};
}

Result encode_image(const Image& img, const std::string& format, std::vector<unsigned char>& bytes) {
  OIIO::Filesystem::IOVecOutput vec;
  auto out = OIIO::ImageOutput::create("image." + format);
  if (!out || !out->supports("ioproxy") || !out->set_ioproxy(&vec))
    return error("encode_image: no in-memory encoder for '" + format + "'");
  OIIO::ImageSpec spec(int(img.width), int(img.height), int(img.channels), OIIO::TypeDesc::UINT8);
  if (format == "jpg") spec.attribute("Compression", "jpeg:85");
  if (!out->open("image." + format, spec)) return error("encode_image: " + out->geterror());
  bool ok = out->write_image(OIIO::TypeDesc::FLOAT, clamped(img).data());
  ok = out->close() && ok;
  if (!ok) return error("encode_image: " + out->geterror());
  bytes = vec.buffer();
  return {};
}

Result warp(const Image& src, const float m[9], int64_t width, int64_t height, const char* filter, Image& r) {
  const int ch = int(src.channels);
  OIIO::ImageSpec in_spec(int(src.width), int(src.height), ch, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf in(in_spec, const_cast<float*>(src.pixels.data()));
  OIIO::ImageSpec out_spec(int(width), int(height), ch, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf out(out_spec, OIIO::InitializePixels::Yes);
  const Imath::M33f M(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
  if (!OIIO::ImageBufAlgo::warp(out, in, M, filter, 0.0f, false, OIIO::ImageBuf::WrapBlack))
    return error("warp failed: " + out.geterror());
  r.width = width;
  r.height = height;
  r.channels = src.channels;
  r.pixels.resize(size_t(width * height * src.channels));
  out.get_pixels(OIIO::ROI(0, int(width), 0, int(height), 0, 1, 0, ch), OIIO::TypeDesc::FLOAT, r.pixels.data());
  return {};
}

const Api kApi{kAbi, read_image_rgb, write_image, encode_image, warp, av::video_open, av::video_next, av::video_close};

}  // namespace

}  // namespace auface::io::codec

extern "C" __attribute__((visibility("default"))) const auface::io::codec::Api* auface_codec_api() {
  return &auface::io::codec::kApi;
}
