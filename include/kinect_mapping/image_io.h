#pragma once
/// Depth and color images on disk (PNG, binary PGM) and a small raster canvas for plots.
#include <cstdint>
#include <string>
#include <vector>

namespace kinect_mapping
{
/// A row-major image with interleaved channels.
template <typename T>
struct Image
{
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<T> data;

  Image() = default;
  Image(int width_, int height_, int channels_ = 1, T fill = T())
    : width(width_), height(height_), channels(channels_),
      data(static_cast<size_t>(width_) * height_ * channels_, fill)
  {
  }

  bool empty() const { return data.empty(); }
  T& at(int x, int y, int c = 0) { return data[(static_cast<size_t>(y) * width + x) * channels + c]; }
  const T& at(int x, int y, int c = 0) const
  {
    return data[(static_cast<size_t>(y) * width + x) * channels + c];
  }
};

/// 16-bit single-channel image: raw depth as stored in the file (the depth scale is the caller's).
using Image16 = Image<uint16_t>;
/// 8-bit image, 1 (gray) or 3 (RGB) channels.
using Image8 = Image<uint8_t>;

// Every function below throws std::runtime_error whose message starts with the file name.

/// Reads a 16-bit grayscale PNG (TUM depth); any other PNG type is an error.
Image16 readPng16(const std::string& path);
/// Reads any 8- or 16-bit PNG as 8-bit with `channels` = 1 (luminance) or 3 (RGB); alpha is dropped.
Image8 readPng8(const std::string& path, int channels = 3);
/// Writes a 16-bit grayscale PNG; `image` must have one channel.
void writePng(const std::string& path, const Image16& image);
/// Writes an 8-bit gray (1 channel) or RGB (3 channels) PNG.
void writePng(const std::string& path, const Image8& image);

/// Reads a binary PGM (P5); maxval > 255 means 16-bit big-endian samples, as slambook2 depth is.
Image16 readPgm16(const std::string& path);
/// Writes a binary 16-bit PGM (P5, maxval 65535, big-endian).
void writePgm16(const std::string& path, const Image16& image);

/// Reads a depth image stored as 16-bit PNG or PGM, recognized by its first bytes, not its name.
Image16 readDepthImage(const std::string& path);

/// 8-bit RGB color.
struct Rgb
{
  uint8_t r = 0;
  uint8_t g = 0;
  uint8_t b = 0;
};

/// An RGB raster for plots; drawing outside the image is clipped, never an error.
class Canvas
{
public:
  Canvas(int width, int height, Rgb background = {255, 255, 255});

  int width() const { return image_.width; }
  int height() const { return image_.height; }

  void setPixel(int x, int y, Rgb color);
  /// A filled square of side 2 * radius + 1 centered on (x, y).
  void point(int x, int y, Rgb color, int radius = 0);
  /// Bresenham line; `thickness` > 1 widens it with square dots.
  void line(int x0, int y0, int x1, int y1, Rgb color, int thickness = 1);
  /// Inclusive corners, in either order.
  void fillRect(int x0, int y0, int x1, int y1, Rgb color);
  void rectOutline(int x0, int y0, int x1, int y1, Rgb color);
  /// Draws `text` with the built-in 5x7 font (ASCII 32..126; descenders use an 8th row),
  /// top-left at (x, y), each font pixel a `scale` x `scale` block; returns the x just past the
  /// last glyph.
  int text(int x, int y, const std::string& text, Rgb color, int scale = 1);
  /// Width in pixels that text() would use.
  static int textWidth(const std::string& text, int scale = 1);
  static int textHeight(int scale = 1) { return 8 * scale; }

  const Image8& image() const { return image_; }
  void writePng(const std::string& path) const;

private:
  Image8 image_;
};
}  // namespace kinect_mapping
