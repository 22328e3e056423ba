#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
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

TEST(ImageIo, Png16RoundTrip)
{
  const Image16 original = makeDepthRamp(37, 23);
  const std::string path = tempPath("depth.png");
  writePng(path, original);
  const Image16 loaded = readPng16(path);
  EXPECT_EQ(loaded.width, 37);
  EXPECT_EQ(loaded.height, 23);
  EXPECT_EQ(loaded.channels, 1);
  EXPECT_EQ(loaded.data, original.data);
  EXPECT_EQ(readDepthImage(path).data, original.data);
  std::remove(path.c_str());
}

TEST(ImageIo, RgbAndGrayPngRoundTrip)
{
  Image8 rgb(31, 17, 3);
  for (size_t i = 0; i < rgb.data.size(); ++i)
    rgb.data[i] = static_cast<uint8_t>(i * 7 + 3);
  const std::string path = tempPath("rgb.png");
  writePng(path, rgb);
  const Image8 loaded = readPng8(path, 3);
  EXPECT_EQ(loaded.width, 31);
  EXPECT_EQ(loaded.height, 17);
  EXPECT_EQ(loaded.channels, 3);
  EXPECT_EQ(loaded.data, rgb.data);

  Image8 gray(13, 9, 1);
  for (size_t i = 0; i < gray.data.size(); ++i)
    gray.data[i] = static_cast<uint8_t>(i * 3);
  writePng(path, gray);
  EXPECT_EQ(readPng8(path, 1).data, gray.data);
  const Image8 expanded = readPng8(path, 3);
  ASSERT_EQ(expanded.channels, 3);
  EXPECT_EQ(expanded.at(5, 4, 0), gray.at(5, 4));
  EXPECT_EQ(expanded.at(5, 4, 2), gray.at(5, 4));
  std::remove(path.c_str());
}

TEST(ImageIo, Pgm16RoundTripIsBigEndian)
{
  const Image16 original = makeDepthRamp(20, 10);
  const std::string path = tempPath("depth.pgm");
  writePgm16(path, original);
  {
    std::ifstream in(path, std::ios::binary);
    std::string header((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_EQ(header.compare(0, 15, "P5\n20 10\n65535\n"), 0);
    // Pixel (2, 0) = 256: high byte first.
    EXPECT_EQ(static_cast<uint8_t>(header[15 + 4]), 1);
    EXPECT_EQ(static_cast<uint8_t>(header[15 + 5]), 0);
  }
  EXPECT_EQ(readPgm16(path).data, original.data);
  EXPECT_EQ(readDepthImage(path).data, original.data);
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
  const Image16 depth = readPng16(test::dataPath("tum_single/TUM_depth.png"));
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

  const Image8 color = readPng8(test::dataPath("tum_single/TUM_color.png"), 3);
  EXPECT_EQ(color.width, 640);
  EXPECT_EQ(color.height, 480);
  EXPECT_EQ(color.channels, 3);
}

TEST(ImageIo, ErrorsNameTheFile)
{
  const std::string missing = tempPath("missing.png");
  EXPECT_NE(errorOf([&] { readPng16(missing); }).find(missing), std::string::npos);
  EXPECT_NE(errorOf([&] { readPgm16(missing); }).find(missing), std::string::npos);

  const std::string color = test::dataPath("tum_single/TUM_color.png");
  const std::string wrong_type = errorOf([&] { readPng16(color); });
  EXPECT_NE(wrong_type.find(color), std::string::npos);
  EXPECT_NE(wrong_type.find("16-bit grayscale"), std::string::npos) << wrong_type;

  const std::string garbage = tempPath("garbage.png");
  {
    std::ofstream out(garbage, std::ios::binary);
    out << "\x89PNG\r\n\x1a\n this is not really a png";
  }
  EXPECT_NE(errorOf([&] { readPng8(garbage); }).find(garbage), std::string::npos);
  EXPECT_NE(errorOf([&] { readDepthImage(garbage); }).find(garbage), std::string::npos);

  const std::string truncated = tempPath("truncated.pgm");
  {
    std::ofstream out(truncated, std::ios::binary);
    out << "P5\n640 480\n65535\n" << std::string(1000, '\0');
  }
  const std::string truncated_error = errorOf([&] { readPgm16(truncated); });
  EXPECT_NE(truncated_error.find(truncated), std::string::npos);
  EXPECT_NE(truncated_error.find("truncated"), std::string::npos);

  const std::string text_file = tempPath("text.pgm");
  {
    std::ofstream out(text_file);
    out << "hello";
  }
  EXPECT_NE(errorOf([&] { readDepthImage(text_file); }).find(text_file), std::string::npos);

  EXPECT_NE(errorOf([&] { writePng("/nonexistent_dir/x.png", makeDepthRamp(4, 4)); }).find("/nonexistent_dir/x.png"),
            std::string::npos);
  for (const std::string& path : {garbage, truncated, text_file})
    std::remove(path.c_str());
}

TEST(ImageIo, CanvasDrawsAndClips)
{
  Canvas canvas(50, 40, {255, 255, 255});
  canvas.fillRect(32, 6, 30, 5, {255, 0, 0});
  EXPECT_EQ(canvas.image().at(31, 5, 0), 255);
  EXPECT_EQ(canvas.image().at(31, 5, 1), 0);
  EXPECT_EQ(canvas.image().at(33, 5, 1), 255);

  canvas.line(0, 39, 49, 0, {0, 0, 255});
  EXPECT_EQ(canvas.image().at(0, 39, 2), 255);
  EXPECT_EQ(canvas.image().at(0, 39, 0), 0);
  EXPECT_EQ(canvas.image().at(49, 0, 0), 0);

  // Far outside: clipped, neither crashes nor hangs.
  canvas.line(-1000000, -1000000, 1000000, 1000000, {0, 255, 0}, 3);
  canvas.point(-5, -5, {0, 0, 0}, 2);
  EXPECT_EQ(canvas.image().at(20, 20, 1), 255);
  EXPECT_EQ(canvas.image().at(20, 20, 0), 0);

  const int end_x = canvas.text(2, 30, "A1", {0, 0, 0});
  EXPECT_EQ(end_x, 2 + 12);
  EXPECT_EQ(Canvas::textWidth("A1"), 11);
  // 'A' has its left column set from row 1 to row 6.
  EXPECT_EQ(canvas.image().at(2, 31, 0), 0);

  const std::string path = tempPath("canvas.png");
  canvas.writePng(path);
  const Image8 loaded = readPng8(path, 3);
  EXPECT_EQ(loaded.data, canvas.image().data);
  std::remove(path.c_str());
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
