#pragma once
// Image files through OpenImageIO (PNG, JPEG, TIFF, EXR, ... by extension). Pixels are
// float, row-major from the top-left, channel-interleaved, values as stored scaled to [0, 1]
// (sRGB-encoded for 8-bit formats; auface treats colours in that space throughout).
#include <cstdint>
#include <string>
#include <vector>

namespace auface::io {

struct Image {
  int64_t width = 0, height = 0, channels = 0;
  std::vector<float> pixels;  // [height, width, channels]
  // The camera's 35 mm-equivalent focal length from the file's EXIF (FocalLengthIn35mmFilm),
  // millimetres; 0 when the file does not record it. read_image_rgb sets it.
  double focal_35mm = 0;
};

// The largest image read_image_rgb() accepts (checked on the header, before allocating).
inline constexpr int64_t kMaxImageSide = 16384;
inline constexpr int64_t kMaxImagePixels = 50000000;

// Reads an image as RGB (grey is replicated, alpha dropped, 16-bit and float scaled to [0, 1]),
// turned upright by its EXIF orientation, with its EXIF 35 mm focal length. InputError naming the file on failure. A truncated
// or partly corrupt file is refused too, unless `damage` is given: then what decoded is
// returned (the rest as the decoder left it: black or grey) and *damage says what was wrong
// (empty when nothing was).
Image read_image_rgb(const std::string& path, std::string* damage = nullptr);
// Writes through a temporary file in the same folder, renamed into place. jpeg_quality
// (1-100) applies to .jpg files (0: OpenImageIO's default).
void write_image(const std::string& path, const Image& img, int jpeg_quality = 0);
// A separable Gaussian blur of standard deviation sigma pixels (edges clamped).
Image gaussian_blur(const Image& img, double sigma);
// The image as file bytes in memory ("png" or "jpg", 8 bits), e.g. to inline in HTML.
std::vector<unsigned char> encode_image(const Image& img, const std::string& format);
// Box-filtered by an integer factor so that the longer side is at most max_side.
Image downscale(const Image& img, int64_t max_side);

}  // namespace auface::io
