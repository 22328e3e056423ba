#pragma once
// sensor_msgs/CompressedImage as image_transport's plugins write it, on OpenCV's codecs:
// `compressed` (color or mono as JPEG or PNG; format "rgb8; jpeg compressed bgr8", or the older
// bare "jpeg") and compressed_depth_image_transport's `compressedDepth` (format
// "16UC1; compressedDepth png": a 12-byte header {int32 format, float depthQuantA, float
// depthQuantB} and a 16-bit PNG; 16UC1 millimetres are the PNG itself, 32FC1 metres are quantized
// inverse depth, stored = depthQuantA / depth + depthQuantB, 0 where there is no reading).
#include <stdexcept>
#include <string>

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

namespace kinect_mapping
{
/// A message the codec cannot read, or an image it cannot write; what() says which and why.
class CompressedImageError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/// True when `format` is a compressedDepth one ("16UC1; compressedDepth png").
bool isCompressedDepthFormat(const std::string& format);

/// Decodes either kind (chosen by its format) into the raw image the publisher had: 16UC1 or
/// 32FC1 depth (NaN where compressedDepth has no reading), color in its original encoding.
sensor_msgs::ImagePtr decodeCompressedImage(const sensor_msgs::CompressedImage& message);

/// Settings of the compressedDepth encoder, compressed_depth_image_transport's defaults.
struct DepthCompression
{
  double depth_max = 10.0;          ///< m; deeper pixels are stored as "no reading"
  double depth_quantization = 100.0;  ///< 32FC1 only: larger = finer steps far away
  int png_level = 9;                ///< 0-9
};

/// Encodes a 16UC1 (mm) or 32FC1 (m) depth image as compressedDepth PNG.
sensor_msgs::CompressedImagePtr encodeCompressedDepth(const sensor_msgs::Image& image,
                                                      const DepthCompression& settings = {});

/// Encodes an rgb8, bgr8, rgba8, bgra8 or mono8 image as image_transport's `compressed`: codec
/// "jpeg" (quality 1-100) or "png" (quality ignored).
sensor_msgs::CompressedImagePtr encodeCompressedColor(const sensor_msgs::Image& image,
                                                      const std::string& codec = "jpeg", int jpeg_quality = 90);
}  // namespace kinect_mapping
