#pragma once
/// Depth and color images on disk (PNG, JPEG, TIFF, PGM through OpenCV).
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

// Images are read and written by OpenCV's imgcodecs. Every function below throws
// std::runtime_error whose message starts with the file name and says why.

/// Reads a 16-bit single-channel image (depth) from PNG, TIFF or PGM, recognized by its content,
/// not its name; any other sample type is an error.
Image16 readDepthImage(const std::string& path);
/// Reads any image OpenCV decodes (PNG, JPEG, TIFF, PGM/PPM, BMP, ...; 8 or 16 bits) as 8-bit
/// with `channels` = 1 (luminance) or 3 (RGB order); alpha is dropped.
Image8 readColorImage(const std::string& path, int channels = 3);
/// readColorImage under the name it had when only PNG was read.
inline Image8 readPng8(const std::string& path, int channels = 3) { return readColorImage(path, channels); }
/// Writes a 16-bit single-channel image losslessly in the format its extension names: .png,
/// .tif/.tiff or .pgm (binary, big-endian samples).
void writeImage(const std::string& path, const Image16& image);
/// Writes an 8-bit gray (1 channel) or RGB (3 channels) image in the format its extension names
/// (.png, .jpg/.jpeg, .tif/.tiff, .pgm for gray, .ppm, .bmp).
void writeImage(const std::string& path, const Image8& image);
}  // namespace kinect_mapping
