#include "io/image.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "error.h"
#include "io/atomic_file.h"
#include "io/codec.h"

namespace auface::io {

namespace fs = std::filesystem;

Image read_image_rgb(const std::string& path, std::string* damage) {
  if (damage) damage->clear();
  io::require_regular_file(path, "image");
  Image img;
  codec::check(codec::api().read_image_rgb(path, img, damage));
  return img;
}

void write_image(const std::string& path, const Image& img, int jpeg_quality) {
  if (img.pixels.size() != size_t(img.width * img.height * img.channels) || img.width <= 0 || img.height <= 0)
    throw Error("write_image('" + path + "'): the pixel buffer does not match " + std::to_string(img.width) + "x" +
                std::to_string(img.height) + "x" + std::to_string(img.channels));
  const codec::Api& api = codec::api();
  const std::string tmp = temp_path_for(path);
  if (const codec::Result r = api.write_image(path, tmp, img, jpeg_quality); r.status != codec::Status::Ok) {
    std::error_code ec;
    fs::remove(tmp, ec);
    codec::check(r);
  }
  replace_file(tmp, path);
}

std::vector<unsigned char> encode_image(const Image& img, const std::string& format) {
  if (img.pixels.size() != size_t(img.width * img.height * img.channels) || img.width <= 0 || img.height <= 0)
    throw Error("encode_image: the pixel buffer does not match " + std::to_string(img.width) + "x" +
                std::to_string(img.height) + "x" + std::to_string(img.channels));
  std::vector<unsigned char> bytes;
  codec::check(codec::api().encode_image(img, format, bytes));
  return bytes;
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
