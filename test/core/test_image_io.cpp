#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include <kinect_mapping/image_io.h>

#include "test_data.h"

using namespace kinect_mapping;

namespace
{
std::string tempPath(const std::string& name)
{
  return "/tmp/kinect_mapping_test_image_io_" + std::to_string(::getpid()) + "_" + name;
}

// Runs `action` and returns the message of the std::runtime_error it must throw.
template <typename Action>
std::string errorOf(Action action)
{
  try
  {
    action();
  }
  catch (const std::runtime_error& error)
  {
    return error.what();
  }
  ADD_FAILURE() << "expected std::runtime_error";
  return "";
}

Image16 makeDepthRamp(int width, int height)
{
  Image16 image(width, height, 1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.at(x, y) = static_cast<uint16_t>((x * 977 + y * 131) % 65536);
  image.at(0, 0) = 0;
  image.at(1, 0) = 65535;
  image.at(2, 0) = 256;  // catches swapped byte order
  return image;
}
}  // namespace

TEST(ImageIo, DepthRoundTripsThroughPngTiffAndPgm)
{
  const Image16 original = makeDepthRamp(37, 23);
  for (const char* extension : {".png", ".tif", ".tiff", ".pgm"})
  {
    SCOPED_TRACE(extension);
    const std::string path = tempPath(std::string("depth") + extension);
    writeImage(path, original);
    const Image16 loaded = readDepthImage(path);
    EXPECT_EQ(loaded.width, 37);
    EXPECT_EQ(loaded.height, 23);
    EXPECT_EQ(loaded.channels, 1);
    EXPECT_EQ(loaded.data, original.data);
    std::remove(path.c_str());
  }
}

TEST(ImageIo, PgmDepthIsBigEndianAsSlambooksIs)
{
  const Image16 original = makeDepthRamp(20, 10);
  const std::string path = tempPath("depth_be.pgm");
  writeImage(path, original);
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.compare(0, 2, "P5"), 0);
  ASSERT_GT(bytes.size(), 400u);
  const size_t raster = bytes.size() - 400;
  // Pixel (2, 0) = 256: high byte first.
  EXPECT_EQ(static_cast<uint8_t>(bytes[raster + 4]), 1);
  EXPECT_EQ(static_cast<uint8_t>(bytes[raster + 5]), 0);
  std::remove(path.c_str());
}

TEST(ImageIo, DepthFormatComesFromTheContentNotTheName)
{
  const Image16 original = makeDepthRamp(8, 6);
  const std::string png = tempPath("depth_named.png"), misnamed = tempPath("depth_named.pgm");
  writeImage(png, original);
  ASSERT_EQ(std::rename(png.c_str(), misnamed.c_str()), 0);
  EXPECT_EQ(readDepthImage(misnamed).data, original.data);
  std::remove(misnamed.c_str());
}

TEST(ImageIo, RgbAndGrayRoundTripLosslessly)
{
  Image8 rgb(31, 17, 3);
  for (size_t i = 0; i < rgb.data.size(); ++i)
    rgb.data[i] = static_cast<uint8_t>(i * 7 + 3);
  Image8 gray(13, 9, 1);
  for (size_t i = 0; i < gray.data.size(); ++i)
    gray.data[i] = static_cast<uint8_t>(i * 3);
  for (const char* extension : {".png", ".tif", ".ppm", ".bmp"})
  {
    SCOPED_TRACE(extension);
    const std::string path = tempPath(std::string("rgb") + extension);
    writeImage(path, rgb);
    const Image8 loaded = readColorImage(path, 3);
    EXPECT_EQ(loaded.width, 31);
    EXPECT_EQ(loaded.height, 17);
    EXPECT_EQ(loaded.channels, 3);
    EXPECT_EQ(loaded.data, rgb.data);
    std::remove(path.c_str());
  }
  for (const char* extension : {".png", ".pgm"})
  {
    SCOPED_TRACE(extension);
    const std::string path = tempPath(std::string("gray") + extension);
    writeImage(path, gray);
    EXPECT_EQ(readColorImage(path, 1).data, gray.data);
    const Image8 expanded = readColorImage(path, 3);
    ASSERT_EQ(expanded.channels, 3);
    EXPECT_EQ(expanded.at(5, 4, 0), gray.at(5, 4));
    EXPECT_EQ(expanded.at(5, 4, 2), gray.at(5, 4));
    std::remove(path.c_str());
  }
}

// JPEG is lossy: a smooth image comes back within a few levels, and red stays red (OpenCV's own
// order is BGR).
TEST(ImageIo, JpegColorRoundTripKeepsRgbOrder)
{
  Image8 rgb(64, 48, 3);
  for (int y = 0; y < rgb.height; ++y)
    for (int x = 0; x < rgb.width; ++x)
    {
      rgb.at(x, y, 0) = static_cast<uint8_t>(x < 32 ? 220 : 30);
      rgb.at(x, y, 1) = static_cast<uint8_t>(60 + y);
      rgb.at(x, y, 2) = static_cast<uint8_t>(x < 32 ? 20 : 200);
    }
  const std::string path = tempPath("color.jpg");
  writeImage(path, rgb);
  {
    std::ifstream in(path, std::ios::binary);
    char magic[2] = {0, 0};
    in.read(magic, 2);
    EXPECT_EQ(static_cast<uint8_t>(magic[0]), 0xff);
    EXPECT_EQ(static_cast<uint8_t>(magic[1]), 0xd8);
  }
  const Image8 loaded = readColorImage(path, 3);
  ASSERT_EQ(loaded.width, 64);
  ASSERT_EQ(loaded.height, 48);
  double error = 0.0;
  for (size_t i = 0; i < rgb.data.size(); ++i)
    error += std::abs(static_cast<int>(loaded.data[i]) - static_cast<int>(rgb.data[i]));
  EXPECT_LT(error / rgb.data.size(), 4.0);
  EXPECT_GT(loaded.at(8, 20, 0), 200);
  EXPECT_LT(loaded.at(8, 20, 2), 40);
  EXPECT_LT(loaded.at(56, 20, 0), 50);
  EXPECT_GT(loaded.at(56, 20, 2), 180);
  EXPECT_GT(readColorImage(path, 1).at(8, 20), 50);
  std::remove(path.c_str());
}

TEST(ImageIo, SixteenBitImageReadAsColorIsScaledTo8Bits)
{
  Image16 depth(4, 2, 1, 0);
  depth.data = {0, 257, 65535, 32896, 0, 0, 0, 0};
  const std::string path = tempPath("sixteen.png");
  writeImage(path, depth);
  const Image8 gray = readColorImage(path, 1);
  EXPECT_EQ(gray.at(1, 0), 1);
  EXPECT_EQ(gray.at(2, 0), 255);
  EXPECT_EQ(gray.at(3, 0), 128);
  std::remove(path.c_str());
}

TEST(ImageIo, ReadsSlambookPgmDepth)
{
  const Image16 depth = readDepthImage(test::dataPath("slambook2/ch5_rgbd/depth/1.pgm"));
  ASSERT_EQ(depth.width, 640);
  ASSERT_EQ(depth.height, 480);
  size_t valid = 0;
  double sum_mm = 0.0;
  for (const uint16_t value : depth.data)
    if (value > 0)
    {
      ++valid;
      sum_mm += value;
    }
  // An indoor Kinect frame in millimetres: most pixels valid, mean depth between 0.5 and 5 m.
  EXPECT_GT(valid, depth.data.size() / 2);
  const double mean_m = sum_mm / valid / 1000.0;
  EXPECT_GT(mean_m, 0.5);
  EXPECT_LT(mean_m, 5.0);
}

TEST(ImageIo, ReadsTumDepthAndColorPng)
{
  const Image16 depth = readDepthImage(test::dataPath("tum_single/TUM_depth.png"));
  ASSERT_EQ(depth.width, 640);
  ASSERT_EQ(depth.height, 480);
  size_t valid = 0;
  double sum = 0.0;
  for (const uint16_t value : depth.data)
    if (value > 0)
    {
      ++valid;
      sum += value;
    }
  EXPECT_GT(valid, depth.data.size() / 2);
  const double mean_m = sum / valid / 5000.0;  // TUM depth factor
  EXPECT_GT(mean_m, 0.5);
  EXPECT_LT(mean_m, 5.0);

  const Image8 color = readColorImage(test::dataPath("tum_single/TUM_color.png"), 3);
  EXPECT_EQ(color.width, 640);
  EXPECT_EQ(color.height, 480);
  EXPECT_EQ(color.channels, 3);
}

TEST(ImageIo, ErrorsNameTheFileAndWhy)
{
  const auto expectError = [](const std::string& error, const std::string& path, const std::string& why) {
    EXPECT_EQ(error.rfind(path + ": ", 0), 0u) << error;
    EXPECT_NE(error.find(why), std::string::npos) << error;
  };
  const std::string missing = tempPath("missing.png");
  expectError(errorOf([&] { readDepthImage(missing); }), missing, "cannot open for reading: No such file");
  expectError(errorOf([&] { readColorImage(missing); }), missing, "cannot open for reading: No such file");

  const std::string color = test::dataPath("tum_single/TUM_color.png");
  expectError(errorOf([&] { readDepthImage(color); }), color,
              "expected a 16-bit single-channel depth image, found 8-bit 3-channel");
  const std::string gray8 = tempPath("gray8.png");
  writeImage(gray8, Image8(4, 2, 1, 50));
  expectError(errorOf([&] { readDepthImage(gray8); }), gray8, "found 8-bit single-channel");

  const std::string corrupt = tempPath("corrupt.png");
  {
    std::ofstream out(corrupt, std::ios::binary);
    out << "\x89PNG\r\n\x1a\n this is not really a png";
  }
  expectError(errorOf([&] { readColorImage(corrupt); }), corrupt, "corrupt or truncated PNG");
  expectError(errorOf([&] { readDepthImage(corrupt); }), corrupt, "corrupt or truncated PNG");

  // Half of a real 16-bit PNG and of a real PGM.
  const std::string whole = tempPath("whole.png"), truncated_png = tempPath("truncated.png");
  writeImage(whole, makeDepthRamp(64, 64));
  {
    std::ifstream in(whole, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(truncated_png, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  expectError(errorOf([&] { readDepthImage(truncated_png); }), truncated_png, "corrupt or truncated PNG");
  const std::string truncated_pgm = tempPath("truncated.pgm");
  std::ofstream(truncated_pgm, std::ios::binary) << "P5\n640 480\n65535\n" << std::string(1000, '\0');
  expectError(errorOf([&] { readDepthImage(truncated_pgm); }), truncated_pgm, "corrupt or truncated PGM");

  const std::string text_file = tempPath("text.pgm");
  std::ofstream(text_file) << "hello";
  expectError(errorOf([&] { readDepthImage(text_file); }), text_file, "not an image file");
  const std::string empty = tempPath("empty.jpg");
  std::ofstream(empty).flush();
  expectError(errorOf([&] { readColorImage(empty); }), empty, "empty file");

  expectError(errorOf([&] { writeImage("/nonexistent_dir/x.png", makeDepthRamp(4, 4)); }), "/nonexistent_dir/x.png",
              "cannot open for writing");
  const std::string jpeg_depth = tempPath("depth.jpg");
  expectError(errorOf([&] { writeImage(jpeg_depth, makeDepthRamp(4, 4)); }), jpeg_depth, ".png, .tif, .tiff or .pgm");
  expectError(errorOf([&] { writeImage(tempPath("noextension"), Image8(2, 2, 3)); }), tempPath("noextension"),
              "no file extension");
  for (const std::string& path : {gray8, corrupt, whole, truncated_png, truncated_pgm, text_file, empty})
    std::remove(path.c_str());
  EXPECT_FALSE(std::ifstream(jpeg_depth).good()) << "a refused write must not leave a file";
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
