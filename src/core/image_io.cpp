#include <kinect_mapping/image_io.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace kinect_mapping
{
namespace
{
[[noreturn]] void fail(const std::string& path, const std::string& what)
{
  throw std::runtime_error(path + ": " + what);
}

std::vector<uint8_t> readBytes(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    fail(path, std::string("cannot open for reading: ") + std::strerror(errno));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad())
    fail(path, std::string("read failed: ") + std::strerror(errno));
  if (bytes.empty())
    fail(path, "empty file, not an image");
  return bytes;
}

// The format named by a file's first bytes, for messages; empty when none is known.
std::string formatOf(const std::vector<uint8_t>& bytes)
{
  const auto starts = [&](std::initializer_list<uint8_t> magic) {
    return bytes.size() >= magic.size() && std::equal(magic.begin(), magic.end(), bytes.begin());
  };
  if (starts({0x89, 'P', 'N', 'G'}))
    return "PNG";
  if (starts({0xff, 0xd8, 0xff}))
    return "JPEG";
  if (starts({'I', 'I', 42, 0}) || starts({'M', 'M', 0, 42}))
    return "TIFF";
  if (starts({'P', '5'}) || starts({'P', '2'}))
    return "PGM";
  if (starts({'P', '6'}) || starts({'P', '3'}))
    return "PPM";
  if (starts({'B', 'M'}))
    return "BMP";
  return "";
}

// Decodes with `flags`; a file OpenCV cannot decode is an error that says whether its format is
// unknown or the file is damaged.
cv::Mat decode(const std::string& path, int flags)
{
  const std::vector<uint8_t> bytes = readBytes(path);
  cv::Mat image;
  try
  {
    image = cv::imdecode(bytes, flags);
  }
  catch (const cv::Exception& error)
  {
    fail(path, "cannot decode: " + error.msg);
  }
  if (!image.empty())
    return image;
  const std::string format = formatOf(bytes);
  if (format.empty())
    fail(path, "not an image file (no PNG, JPEG, TIFF, PGM/PPM or BMP signature)");
  fail(path, "corrupt or truncated " + format + " file: OpenCV cannot decode it");
}

std::string describe(const cv::Mat& image)
{
  static const char* const kDepths[] = {"8-bit", "8-bit signed", "16-bit", "16-bit signed",
                                        "32-bit integer", "32-bit float", "64-bit float", "16-bit float"};
  const std::string depth = kDepths[std::min(image.depth(), 7)];
  return depth + " " + (image.channels() == 1 ? std::string("single-channel")
                                              : std::to_string(image.channels()) + "-channel");
}

std::string lowerExtension(const std::string& path)
{
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash))
    return "";
  std::string extension = path.substr(dot);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

void checkImage(const std::string& path, int width, int height, int channels, size_t size)
{
  if (width <= 0 || height <= 0)
    fail(path, "cannot write an empty image");
  if (size != static_cast<size_t>(width) * height * channels)
    fail(path, "image data size does not match width x height x channels");
}

// Encodes as `extension` names and writes the file itself, so that a failed write says why.
void encodeAndWrite(const std::string& path, const cv::Mat& image, const std::string& extension)
{
  std::vector<uint8_t> bytes;
  std::vector<int> parameters;
  // Depth images compress well at a low level; speed matters more than the last percent.
  if (extension == ".png")
    parameters = {cv::IMWRITE_PNG_COMPRESSION, 3};
  else if (extension == ".jpg" || extension == ".jpeg")
    parameters = {cv::IMWRITE_JPEG_QUALITY, 95};
  bool encoded = false;
  try
  {
    encoded = cv::imencode(extension, image, bytes, parameters);
  }
  catch (const cv::Exception& error)
  {
    fail(path, "cannot encode as " + extension + ": " + error.msg);
  }
  if (!encoded)
    fail(path, "cannot encode as " + extension);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    fail(path, std::string("cannot open for writing: ") + std::strerror(errno));
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out)
    fail(path, std::string("write failed: ") + std::strerror(errno));
}

void writeRgb(const std::string& path, const Image8& image, const std::string& extension)
{
  checkImage(path, image.width, image.height, image.channels, image.data.size());
  if (image.channels != 1 && image.channels != 3)
    fail(path, "8-bit images have 1 or 3 channels, got " + std::to_string(image.channels));
  const cv::Mat view(image.height, image.width, CV_8UC(image.channels), const_cast<uint8_t*>(image.data.data()));
  if (image.channels == 1)
  {
    encodeAndWrite(path, view, extension);
    return;
  }
  cv::Mat bgr;
  cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  encodeAndWrite(path, bgr, extension);
}
}  // namespace

Image16 readDepthImage(const std::string& path)
{
  const cv::Mat image = decode(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (image.type() != CV_16UC1)
    fail(path, "expected a 16-bit single-channel depth image, found " + describe(image));
  Image16 result(image.cols, image.rows, 1);
  for (int y = 0; y < image.rows; ++y)
    std::memcpy(&result.at(0, y), image.ptr<uint16_t>(y), static_cast<size_t>(image.cols) * sizeof(uint16_t));
  return result;
}

Image8 readColorImage(const std::string& path, int channels)
{
  if (channels != 1 && channels != 3)
    fail(path, "readColorImage reads 1 or 3 channels, got " + std::to_string(channels));
  // IMREAD_COLOR and IMREAD_GRAYSCALE reduce 16-bit samples to 8 and add or drop channels.
  cv::Mat image = decode(path, channels == 3 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  if (channels == 3)
    cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
  if (image.type() != CV_8UC(channels))
    fail(path, "unexpected " + describe(image) + " image after conversion");
  Image8 result(image.cols, image.rows, channels);
  for (int y = 0; y < image.rows; ++y)
    std::memcpy(&result.at(0, y), image.ptr<uint8_t>(y), static_cast<size_t>(image.cols) * channels);
  return result;
}

void writeImage(const std::string& path, const Image16& image)
{
  const std::string extension = lowerExtension(path);
  if (extension != ".png" && extension != ".tif" && extension != ".tiff" && extension != ".pgm")
    fail(path, "16-bit images are written as .png, .tif, .tiff or .pgm, not '" + extension + "'");
  if (image.channels != 1)
    fail(path, "16-bit images have 1 channel, got " + std::to_string(image.channels));
  checkImage(path, image.width, image.height, 1, image.data.size());
  const cv::Mat view(image.height, image.width, CV_16UC1, const_cast<uint16_t*>(image.data.data()));
  encodeAndWrite(path, view, extension);
}

void writeImage(const std::string& path, const Image8& image)
{
  const std::string extension = lowerExtension(path);
  if (extension.empty())
    fail(path, "no file extension to name the image format (.png, .jpg, .tif, .pgm, .ppm, .bmp)");
  if (image.channels == 3 && extension == ".pgm")
    fail(path, "PGM holds gray images; write RGB as .ppm, .png, .jpg or .tif");
  writeRgb(path, image, extension);
}
}  // namespace kinect_mapping
