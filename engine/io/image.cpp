#include "io/image.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

namespace fs = std::filesystem;

Image read_image_rgb(const std::string& path, std::string* damage) {
  if (damage) damage->clear();
  if (!io::path_exists(path)) throw InputError("cannot open image '" + path + "': no such file");
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw InputError("cannot read image '" + path + "': " + OIIO::geterror() + " (not an image, or corrupt)");
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    throw InputError("image '" + path + "' has no pixels");
  // Bounded before anything is allocated: the header alone can claim 100000^2 pixels.
  if (spec.width > kMaxImageSide || spec.height > kMaxImageSide ||
      int64_t(spec.width) * spec.height > kMaxImagePixels || spec.nchannels > 64)
    throw InputError("image '" + path + "' is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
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
      throw InputError("reading image '" + path + "' failed: " + problem + " (truncated or corrupt: re-export or " +
                       "re-download it" +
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
    if (up.has_error()) throw InputError("image '" + path + "': cannot apply its EXIF orientation: " + up.geterror());
    width = up.spec().width;
    height = up.spec().height;
    std::vector<float> turned(raw.size());
    up.get_pixels(up.roi(), OIIO::TypeDesc::FLOAT, turned.data());
    raw.swap(turned);
  }
  Image img;
  img.width = width;
  img.height = height;
  img.channels = 3;
  // A focal length is in the file's own metadata or nowhere; an implausible one (a corrupt
  // tag) is dropped rather than trusted.
  const float f35 = spec.get_float_attribute("Exif:FocalLengthIn35mmFilm", 0.0f);
  if (std::isfinite(f35) && f35 >= 4 && f35 <= 2000) img.focal_35mm = f35;
  img.pixels.resize(size_t(img.width) * img.height * 3);
  for (int64_t i = 0; i < img.width * img.height; ++i)
    for (int c = 0; c < 3; ++c) {
      const int src = spec.nchannels >= 3 ? c : 0;
      img.pixels[3 * i + c] = std::clamp(raw[i * spec.nchannels + src], 0.0f, 1.0f);
    }
  return img;
}

void write_image(const std::string& path, const Image& img, int jpeg_quality) {
  if (img.pixels.size() != size_t(img.width * img.height * img.channels) || img.width <= 0 || img.height <= 0)
    throw Error("write_image('" + path + "'): the pixel buffer does not match " + std::to_string(img.width) + "x" +
                std::to_string(img.height) + "x" + std::to_string(img.channels));
  const std::string tmp = temp_path_for(path);
  {
    auto out = OIIO::ImageOutput::create(path);
    if (!out)
      throw InputError("cannot write '" + path + "': no image format for this extension (use .png, .jpg, .tif, .exr)");
    OIIO::ImageSpec spec(int(img.width), int(img.height), int(img.channels), OIIO::TypeDesc::UINT8);
    if (jpeg_quality > 0) spec.attribute("Compression", "jpeg:" + std::to_string(std::clamp(jpeg_quality, 1, 100)));
    // zlib level 3 instead of OpenImageIO's 6: a 512 px overlay 443 -> 453 kB, the three pictures
    // of a fit 0.35 -> 0.30 s.
    spec.attribute("png:compressionLevel", 3);
    if (!out->open(tmp, spec))
      throw InputError("cannot write '" + path + "': " + out->geterror() + " (does the folder exist, is it writable?)");
    std::vector<float> clamped(img.pixels.size());
    for (size_t i = 0; i < clamped.size(); ++i) clamped[i] = std::clamp(img.pixels[i], 0.0f, 1.0f);
    bool ok = out->write_image(OIIO::TypeDesc::FLOAT, clamped.data());
    ok = out->close() && ok;  // close() flushes: a full disk shows here
    const std::string err = out->geterror();
    if (!ok) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error("writing '" + path + "' failed: " + err);
    }
  }
  replace_file(tmp, path);
}

std::vector<unsigned char> encode_image(const Image& img, const std::string& format) {
  if (img.pixels.size() != size_t(img.width * img.height * img.channels) || img.width <= 0 || img.height <= 0)
    throw Error("encode_image: the pixel buffer does not match " + std::to_string(img.width) + "x" +
                std::to_string(img.height) + "x" + std::to_string(img.channels));
  OIIO::Filesystem::IOVecOutput vec;
  auto out = OIIO::ImageOutput::create("image." + format);
  if (!out || !out->supports("ioproxy") || !out->set_ioproxy(&vec))
    throw Error("encode_image: no in-memory encoder for '" + format + "'");
  OIIO::ImageSpec spec(int(img.width), int(img.height), int(img.channels), OIIO::TypeDesc::UINT8);
  if (format == "jpg") spec.attribute("Compression", "jpeg:85");
  if (!out->open("image." + format, spec)) throw Error("encode_image: " + out->geterror());
  std::vector<float> clamped(img.pixels.size());
  for (size_t i = 0; i < clamped.size(); ++i) clamped[i] = std::clamp(img.pixels[i], 0.0f, 1.0f);
  bool ok = out->write_image(OIIO::TypeDesc::FLOAT, clamped.data());
  ok = out->close() && ok;
  if (!ok) throw Error("encode_image: " + out->geterror());
  return vec.buffer();
}

Image gaussian_blur(const Image& img, double sigma) {
  if (!(sigma > 0)) return img;
  const int r = std::max(1, int(std::ceil(3 * sigma)));
  std::vector<float> k(size_t(2 * r + 1));
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[size_t(i + r)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (float& w : k) w = float(w / sum);
  const int64_t W = img.width, H = img.height, C = img.channels;
  // One pass along x (dx = 1) or y (dx = 0) from src into dst.
  auto pass = [&](const std::vector<float>& src, std::vector<float>& dst, bool along_x) {
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x)
        for (int64_t c = 0; c < C; ++c) {
          float acc = 0;
          for (int i = -r; i <= r; ++i) {
            const int64_t xx = along_x ? std::clamp<int64_t>(x + i, 0, W - 1) : x;
            const int64_t yy = along_x ? y : std::clamp<int64_t>(y + i, 0, H - 1);
            acc += k[size_t(i + r)] * src[size_t((yy * W + xx) * C + c)];
          }
          dst[size_t((y * W + x) * C + c)] = acc;
        }
  };
  Image out = img;
  std::vector<float> tmp(img.pixels.size());
  pass(img.pixels, tmp, true);
  pass(tmp, out.pixels, false);
  return out;
}

Image downscale(const Image& img, int64_t max_side) {
  const int64_t side = std::max(img.width, img.height);
  if (side <= max_side) return img;
  const int64_t f = (side + max_side - 1) / max_side;  // integer box filter
  Image o{img.width / f, img.height / f, img.channels, {}};
  o.pixels.assign(size_t(o.width * o.height * o.channels), 0.0f);
  for (int64_t y = 0; y < o.height; ++y)
    for (int64_t x = 0; x < o.width; ++x)
      for (int64_t c = 0; c < o.channels; ++c) {
        float s = 0;
        for (int64_t v = 0; v < f; ++v)
          for (int64_t u = 0; u < f; ++u)
            s += img.pixels[size_t(((y * f + v) * img.width + x * f + u) * img.channels + c)];
        o.pixels[size_t((y * o.width + x) * o.channels + c)] = s / float(f * f);
      }
  return o;
}

}  // namespace auface::io
