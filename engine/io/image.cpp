#include "io/image.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <algorithm>
#include <filesystem>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

namespace fs = std::filesystem;

Image read_image_rgb(const std::string& path) {
  if (!fs::exists(path)) throw InputError("cannot open image '" + path + "': no such file");
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw InputError("cannot read image '" + path + "': " + OIIO::geterror() + " (not an image, or corrupt)");
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    throw InputError("image '" + path + "' has no pixels");
  std::vector<float> raw(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, raw.data()))
    throw InputError("reading image '" + path + "' failed: " + in->geterror() + " (truncated?)");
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
  img.pixels.resize(size_t(img.width) * img.height * 3);
  for (int64_t i = 0; i < img.width * img.height; ++i)
    for (int c = 0; c < 3; ++c) {
      const int src = spec.nchannels >= 3 ? c : 0;
      img.pixels[3 * i + c] = std::clamp(raw[i * spec.nchannels + src], 0.0f, 1.0f);
    }
  return img;
}

void write_image(const std::string& path, const Image& img) {
  if (img.pixels.size() != size_t(img.width * img.height * img.channels) || img.width <= 0 || img.height <= 0)
    throw Error("write_image('" + path + "'): the pixel buffer does not match " + std::to_string(img.width) + "x" +
                std::to_string(img.height) + "x" + std::to_string(img.channels));
  const std::string tmp = temp_path_for(path);
  {
    auto out = OIIO::ImageOutput::create(path);
    if (!out) throw InputError("cannot write '" + path + "': no image format for this extension (use .png, .jpg, .tif, .exr)");
    OIIO::ImageSpec spec(int(img.width), int(img.height), int(img.channels), OIIO::TypeDesc::UINT8);
    if (!out->open(tmp, spec))
      throw Error("cannot write '" + path + "': " + out->geterror() + " (does the folder exist?)");
    std::vector<float> clamped(img.pixels.size());
    for (size_t i = 0; i < clamped.size(); ++i) clamped[i] = std::clamp(img.pixels[i], 0.0f, 1.0f);
    const bool ok = out->write_image(OIIO::TypeDesc::FLOAT, clamped.data());
    const std::string err = out->geterror();
    out->close();
    if (!ok) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error("writing '" + path + "' failed: " + err);
    }
  }
  replace_file(tmp, path);
}

}  // namespace auface::io
