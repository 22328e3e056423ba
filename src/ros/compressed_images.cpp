#include <kinect_mapping/ros/compressed_images.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <boost/make_shared.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>

namespace kinect_mapping
{
namespace
{
namespace enc = sensor_msgs::image_encodings;

// compressed_depth_image_transport's ConfigHeader: the compression (0 = inverse depth, the only
// one its encoder writes) and the two quantization parameters, in host byte order.
struct DepthHeader
{
  int32_t format;
  float quant_a;
  float quant_b;
};
static_assert(sizeof(DepthHeader) == 12, "compressedDepth's header is 12 bytes");

std::string trim(const std::string& text)
{
  const size_t begin = text.find_first_not_of(' ');
  if (begin == std::string::npos) return "";
  return text.substr(begin, text.find_last_not_of(' ') - begin + 1);
}

// A view of the message's pixels as a cv::Mat (no copy); checks the size.
cv::Mat viewOf(const sensor_msgs::Image& image, int type)
{
  if (image.width == 0 || image.height == 0) throw CompressedImageError("cannot encode an empty image");
  if (image.is_bigendian) throw CompressedImageError("cannot encode a big-endian image");
  const size_t row = static_cast<size_t>(image.width) * CV_ELEM_SIZE(type);
  if (image.step < row || image.data.size() < static_cast<size_t>(image.step) * image.height)
    throw CompressedImageError("image holds fewer bytes than step x height (" + std::to_string(image.data.size()) +
                               " bytes for " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                               " " + image.encoding + ")");
  return cv::Mat(static_cast<int>(image.height), static_cast<int>(image.width), type,
                 const_cast<uint8_t*>(image.data.data()), image.step);
}

sensor_msgs::ImagePtr toMessage(const cv::Mat& mat, const std::string& encoding, const std_msgs::Header& header)
{
  auto image = boost::make_shared<sensor_msgs::Image>();
  image->header = header;
  image->width = static_cast<uint32_t>(mat.cols);
  image->height = static_cast<uint32_t>(mat.rows);
  image->encoding = encoding;
  image->step = static_cast<uint32_t>(mat.cols * mat.elemSize());
  image->data.resize(static_cast<size_t>(image->step) * mat.rows);
  for (int r = 0; r < mat.rows; ++r) std::memcpy(&image->data[static_cast<size_t>(r) * image->step], mat.ptr(r), image->step);
  return image;
}

cv::Mat decodeBuffer(const uint8_t* data, size_t size, const std::string& what)
{
  cv::Mat decoded;
  try
  {
    decoded = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data)), cv::IMREAD_UNCHANGED);
  }
  catch (const cv::Exception& error)
  {
    throw CompressedImageError(what + ": " + error.what());
  }
  if (decoded.empty()) throw CompressedImageError(what + ": the data is not an image OpenCV can read");
  return decoded;
}

std::vector<uint8_t> encodeBuffer(const std::string& extension, const cv::Mat& mat, const std::vector<int>& params)
{
  std::vector<uint8_t> out;
  try
  {
    if (!cv::imencode(extension, mat, out, params)) throw CompressedImageError("OpenCV could not write " + extension);
  }
  catch (const cv::Exception& error)
  {
    throw CompressedImageError("writing " + extension + ": " + error.what());
  }
  return out;
}

sensor_msgs::ImagePtr decodeDepth(const sensor_msgs::CompressedImage& message)
{
  const size_t split = message.format.find(';');
  const std::string encoding = trim(message.format.substr(0, split));
  const std::string compression = split == std::string::npos ? "" : trim(message.format.substr(split + 1));
  // Older publishers write "compressedDepth" alone, always PNG.
  if (compression != "compressedDepth" && compression != "compressedDepth png")
    throw CompressedImageError("compressedDepth format '" + message.format +
                               "' is not supported (only PNG: '16UC1; compressedDepth png' or "
                               "'32FC1; compressedDepth png')");
  if (encoding != enc::TYPE_16UC1 && encoding != enc::MONO16 && encoding != enc::TYPE_32FC1)
    throw CompressedImageError("compressedDepth of '" + encoding + "' images is not supported (16UC1 or 32FC1)");
  if (message.data.size() <= sizeof(DepthHeader))
    throw CompressedImageError("compressedDepth message of " + std::to_string(message.data.size()) +
                               " bytes: too short for its 12-byte header and a PNG");
  DepthHeader header;
  std::memcpy(&header, message.data.data(), sizeof(header));
  const cv::Mat stored = decodeBuffer(message.data.data() + sizeof(header), message.data.size() - sizeof(header),
                                      "compressedDepth " + message.format);
  if (stored.type() != CV_16UC1)
    throw CompressedImageError("compressedDepth " + message.format + ": the PNG is not 16-bit single-channel");
  if (encoding != enc::TYPE_32FC1) return toMessage(stored, encoding, message.header);

  if (!std::isfinite(header.quant_a) || !std::isfinite(header.quant_b) || header.quant_a <= 0.0f)
    throw CompressedImageError("compressedDepth " + message.format + ": bad quantization parameters in its header");
  cv::Mat metres(stored.rows, stored.cols, CV_32FC1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int r = 0; r < stored.rows; ++r)
  {
    const uint16_t* in = stored.ptr<uint16_t>(r);
    float* out = metres.ptr<float>(r);
    for (int c = 0; c < stored.cols; ++c)
      out[c] = in[c] == 0 ? nan : header.quant_a / (static_cast<float>(in[c]) - header.quant_b);
  }
  return toMessage(metres, encoding, message.header);
}

sensor_msgs::ImagePtr decodeColor(const sensor_msgs::CompressedImage& message)
{
  // "rgb8; jpeg compressed bgr8": the publisher's encoding before the ';'. A bare "jpeg" or "png"
  // (older publishers) gives the image as OpenCV reads it.
  const size_t split = message.format.find(';');
  const std::string original = split == std::string::npos ? "" : trim(message.format.substr(0, split));
  const std::string compression = trim(split == std::string::npos ? message.format : message.format.substr(split + 1));
  if (compression.rfind("jpeg", 0) != 0 && compression.rfind("png", 0) != 0)
    throw CompressedImageError("compressed image format '" + message.format + "' is not supported (jpeg or png)");
  const cv::Mat decoded = decodeBuffer(message.data.data(), message.data.size(), "compressed " + message.format);

  std::string natural;
  if (decoded.type() == CV_8UC1) natural = enc::MONO8;
  else if (decoded.type() == CV_8UC3) natural = enc::BGR8;
  else if (decoded.type() == CV_8UC4) natural = enc::BGRA8;
  else if (decoded.type() == CV_16UC1) natural = enc::MONO16;
  else
    throw CompressedImageError("compressed " + message.format + ": an image of OpenCV type " +
                               std::to_string(decoded.type()) + " is not supported");
  if (original.empty() || original == natural) return toMessage(decoded, natural, message.header);

  cv::Mat converted;
  const int type = decoded.type();
  if (type == CV_8UC3 && original == enc::RGB8) cv::cvtColor(decoded, converted, cv::COLOR_BGR2RGB);
  else if (type == CV_8UC3 && original == enc::MONO8) cv::cvtColor(decoded, converted, cv::COLOR_BGR2GRAY);
  else if (type == CV_8UC4 && original == enc::RGBA8) cv::cvtColor(decoded, converted, cv::COLOR_BGRA2RGBA);
  else if (type == CV_8UC1 && original == enc::RGB8) cv::cvtColor(decoded, converted, cv::COLOR_GRAY2RGB);
  else if (type == CV_8UC1 && original == enc::BGR8) cv::cvtColor(decoded, converted, cv::COLOR_GRAY2BGR);
  else if (type == CV_16UC1 && original == enc::TYPE_16UC1) converted = decoded;
  else
    throw CompressedImageError("compressed " + message.format + ": cannot turn the decoded " + natural +
                               " image into " + original);
  return toMessage(converted, original, message.header);
}
}  // namespace

bool isCompressedDepthFormat(const std::string& format)
{
  return format.find("compressedDepth") != std::string::npos;
}

sensor_msgs::ImagePtr decodeCompressedImage(const sensor_msgs::CompressedImage& message)
{
  if (message.data.empty()) throw CompressedImageError("compressed image '" + message.format + "' holds no data");
  return isCompressedDepthFormat(message.format) ? decodeDepth(message) : decodeColor(message);
}

sensor_msgs::CompressedImagePtr encodeCompressedDepth(const sensor_msgs::Image& image,
                                                      const DepthCompression& settings)
{
  if (!(settings.depth_max > 0.0) || !(settings.depth_quantization > 0.0) || settings.png_level < 0 ||
      settings.png_level > 9)
    throw CompressedImageError("compressedDepth needs depth_max > 0, depth_quantization > 0 and png_level 0-9");
  DepthHeader header{0, 0.0f, 0.0f};
  cv::Mat stored;
  if (image.encoding == enc::TYPE_16UC1 || image.encoding == enc::MONO16)
  {
    stored = viewOf(image, CV_16UC1).clone();
    const double limit = settings.depth_max * 1000.0;
    stored.setTo(0, stored > std::min(limit, 65535.0));
  }
  else if (image.encoding == enc::TYPE_32FC1)
  {
    const cv::Mat metres = viewOf(image, CV_32FC1);
    const float z0 = static_cast<float>(settings.depth_quantization);
    const float depth_max = static_cast<float>(settings.depth_max);
    header.quant_a = z0 * (z0 + 1.0f);
    header.quant_b = 1.0f - header.quant_a / depth_max;
    stored.create(metres.rows, metres.cols, CV_16UC1);
    for (int r = 0; r < metres.rows; ++r)
    {
      const float* in = metres.ptr<float>(r);
      uint16_t* out = stored.ptr<uint16_t>(r);
      for (int c = 0; c < metres.cols; ++c)
      {
        // Truncation, as the reference encoder does; too close for 16 bits stays at the top code.
        const float depth = in[c];
        if (!(depth > 0.0f) || !(depth < depth_max))
          out[c] = 0;
        else
          out[c] = static_cast<uint16_t>(std::min(header.quant_a / depth + header.quant_b, 65535.0f));
      }
    }
  }
  else
    throw CompressedImageError("compressedDepth encodes 16UC1 or 32FC1 depth, not '" + image.encoding + "'");

  const std::vector<uint8_t> png = encodeBuffer(".png", stored, {cv::IMWRITE_PNG_COMPRESSION, settings.png_level});
  auto message = boost::make_shared<sensor_msgs::CompressedImage>();
  message->header = image.header;
  message->format = (image.encoding == enc::MONO16 ? std::string(enc::TYPE_16UC1) : image.encoding) +
                    "; compressedDepth png";
  message->data.resize(sizeof(header) + png.size());
  std::memcpy(message->data.data(), &header, sizeof(header));
  std::memcpy(message->data.data() + sizeof(header), png.data(), png.size());
  return message;
}

sensor_msgs::CompressedImagePtr encodeCompressedColor(const sensor_msgs::Image& image, const std::string& codec,
                                                      int jpeg_quality)
{
  if (codec != "jpeg" && codec != "png")
    throw CompressedImageError("compressed images are jpeg or png, not '" + codec + "'");
  if (codec == "jpeg" && (jpeg_quality < 1 || jpeg_quality > 100))
    throw CompressedImageError("JPEG quality " + std::to_string(jpeg_quality) + " is outside 1-100");
  // OpenCV writes BGR(A) or gray; image_transport's format names what was written after the codec.
  cv::Mat written;
  std::string written_encoding = enc::BGR8;
  if (image.encoding == enc::RGB8) cv::cvtColor(viewOf(image, CV_8UC3), written, cv::COLOR_RGB2BGR);
  else if (image.encoding == enc::BGR8) written = viewOf(image, CV_8UC3);
  else if (image.encoding == enc::MONO8) written = viewOf(image, CV_8UC1), written_encoding = enc::MONO8;
  else if (image.encoding == enc::RGBA8 || image.encoding == enc::BGRA8)
  {
    // JPEG has no alpha: the color alone.
    cv::cvtColor(viewOf(image, CV_8UC4), written, image.encoding == enc::RGBA8 ? cv::COLOR_RGBA2BGR : cv::COLOR_BGRA2BGR);
  }
  else
    throw CompressedImageError("compressed color encodes rgb8, bgr8, rgba8, bgra8 or mono8, not '" + image.encoding + "'");

  const std::vector<int> params = codec == "jpeg" ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, jpeg_quality}
                                                  : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 3};
  auto message = boost::make_shared<sensor_msgs::CompressedImage>();
  message->header = image.header;
  const std::string original = image.encoding == enc::RGBA8 ? std::string(enc::RGB8)
                               : image.encoding == enc::BGRA8 ? std::string(enc::BGR8)
                                                              : image.encoding;
  message->format = original + "; " + codec + " compressed " + written_encoding;
  message->data = encodeBuffer("." + codec, written, params);
  return message;
}
}  // namespace kinect_mapping
