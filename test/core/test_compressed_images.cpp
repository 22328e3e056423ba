// The CompressedImage codec (src/ros/compressed_images.h): round trips of image_transport's
// compressed and compressedDepth layouts, and clear errors for what it cannot read.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>
#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/ros/compressed_images.h>

namespace km = kinect_mapping;
namespace enc = sensor_msgs::image_encodings;

namespace
{
sensor_msgs::Image image(int width, int height, const std::string& encoding, int bytes_per_pixel)
{
  sensor_msgs::Image out;
  out.header.stamp.fromSec(12.5);
  out.header.frame_id = "camera_depth_optical_frame";
  out.width = width;
  out.height = height;
  out.encoding = encoding;
  out.step = width * bytes_per_pixel;
  out.data.resize(static_cast<size_t>(out.step) * height);
  return out;
}

// A slanted wall from 0.5 to 9 m with holes: every depth the codec's range covers.
sensor_msgs::Image millimetres()
{
  sensor_msgs::Image out = image(64, 48, enc::TYPE_16UC1, 2);
  uint16_t* mm = reinterpret_cast<uint16_t*>(out.data.data());
  for (int i = 0; i < 64 * 48; ++i) mm[i] = i % 17 == 0 ? 0 : static_cast<uint16_t>(500 + (i * 37) % 8500);
  return out;
}

sensor_msgs::Image metres()
{
  sensor_msgs::Image out = image(64, 48, enc::TYPE_32FC1, 4);
  float* m = reinterpret_cast<float*>(out.data.data());
  for (int i = 0; i < 64 * 48; ++i)
    m[i] = i % 17 == 0 ? std::numeric_limits<float>::quiet_NaN() : 0.5f + 8.5f * static_cast<float>(i) / (64 * 48);
  return out;
}

// Smooth color, as a camera sees a room: JPEG keeps it within a few levels.
sensor_msgs::Image colors()
{
  sensor_msgs::Image out = image(64, 48, enc::RGB8, 3);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
    {
      uint8_t* p = &out.data[(y * 64 + x) * 3];
      p[0] = static_cast<uint8_t>(200);
      p[1] = static_cast<uint8_t>(40 + 2 * x);
      p[2] = static_cast<uint8_t>(30 + 3 * y);
    }
  return out;
}
}  // namespace

TEST(CompressedImages, Depth16RoundTripIsExact)
{
  const sensor_msgs::Image depth = millimetres();
  const sensor_msgs::CompressedImagePtr compressed = km::encodeCompressedDepth(depth);
  EXPECT_EQ(compressed->format, "16UC1; compressedDepth png");
  EXPECT_LT(compressed->data.size(), depth.data.size());
  int32_t header_format = -1;
  std::memcpy(&header_format, compressed->data.data(), 4);
  EXPECT_EQ(header_format, 0);
  // The PNG's signature follows the 12-byte header.
  EXPECT_EQ(compressed->data[12 + 1], 'P');

  const sensor_msgs::ImagePtr decoded = km::decodeCompressedImage(*compressed);
  EXPECT_EQ(decoded->encoding, enc::TYPE_16UC1);
  EXPECT_EQ(decoded->width, depth.width);
  EXPECT_EQ(decoded->height, depth.height);
  EXPECT_EQ(decoded->step, depth.step);
  EXPECT_EQ(decoded->header.stamp, depth.header.stamp);
  EXPECT_EQ(decoded->header.frame_id, depth.header.frame_id);
  EXPECT_EQ(decoded->data, depth.data);
}

TEST(CompressedImages, Depth16BeyondDepthMaxIsNoReading)
{
  sensor_msgs::Image depth = millimetres();
  reinterpret_cast<uint16_t*>(depth.data.data())[1] = 12000;
  const sensor_msgs::ImagePtr decoded = km::decodeCompressedImage(*km::encodeCompressedDepth(depth));
  EXPECT_EQ(reinterpret_cast<const uint16_t*>(decoded->data.data())[1], 0);
}

TEST(CompressedImages, Depth32RoundTripIsWithinTheQuantization)
{
  const sensor_msgs::Image depth = metres();
  const km::DepthCompression settings;
  const sensor_msgs::CompressedImagePtr compressed = km::encodeCompressedDepth(depth, settings);
  EXPECT_EQ(compressed->format, "32FC1; compressedDepth png");
  float quant[2];
  std::memcpy(quant, compressed->data.data() + 4, 8);
  const float z0 = settings.depth_quantization;
  EXPECT_FLOAT_EQ(quant[0], z0 * (z0 + 1));
  EXPECT_FLOAT_EQ(quant[1], 1 - quant[0] / settings.depth_max);

  const sensor_msgs::ImagePtr decoded = km::decodeCompressedImage(*compressed);
  ASSERT_EQ(decoded->encoding, enc::TYPE_32FC1);
  ASSERT_EQ(decoded->data.size(), depth.data.size());
  const float* in = reinterpret_cast<const float*>(depth.data.data());
  const float* out = reinterpret_cast<const float*>(decoded->data.data());
  double worst = 0;
  for (size_t i = 0; i < depth.data.size() / 4; ++i)
  {
    if (std::isnan(in[i]))
    {
      EXPECT_TRUE(std::isnan(out[i])) << i;
      continue;
    }
    // One step of inverse depth is depth^2 / depthQuantA: 2.5 mm at 5 m, 8 mm at 9 m.
    const double step = in[i] * in[i] / quant[0];
    EXPECT_NEAR(out[i], in[i], 1.01 * step + 1e-5) << i;
    EXPECT_GE(out[i], in[i] - 1e-5) << i;  // truncated codes read back no nearer
    worst = std::max(worst, std::abs(out[i] - in[i]) / step);
  }
  EXPECT_GT(worst, 0.1);  // it is quantized, not stored as is
}

TEST(CompressedImages, JpegColorIsClose)
{
  const sensor_msgs::Image color = colors();
  const sensor_msgs::CompressedImagePtr compressed = km::encodeCompressedColor(color, "jpeg", 90);
  EXPECT_EQ(compressed->format, "rgb8; jpeg compressed bgr8");
  EXPECT_EQ(compressed->data[0], 0xFF);
  EXPECT_EQ(compressed->data[1], 0xD8);
  const sensor_msgs::ImagePtr decoded = km::decodeCompressedImage(*compressed);
  ASSERT_EQ(decoded->encoding, enc::RGB8);
  ASSERT_EQ(decoded->data.size(), color.data.size());
  double total = 0;
  for (size_t i = 0; i < color.data.size(); ++i) total += std::abs(int(decoded->data[i]) - int(color.data[i]));
  // Channels in order (red stays 200, not swapped with blue) and within a few levels on average.
  EXPECT_LT(total / color.data.size(), 4.0);
  EXPECT_NEAR(decoded->data[0], 200, 8);
}

TEST(CompressedImages, PngColorIsExactAndBgrStaysBgr)
{
  sensor_msgs::Image color = colors();
  color.encoding = enc::BGR8;
  const sensor_msgs::CompressedImagePtr compressed = km::encodeCompressedColor(color, "png");
  EXPECT_EQ(compressed->format, "bgr8; png compressed bgr8");
  const sensor_msgs::ImagePtr decoded = km::decodeCompressedImage(*compressed);
  EXPECT_EQ(decoded->encoding, enc::BGR8);
  EXPECT_EQ(decoded->data, color.data);
}

TEST(CompressedImages, BareJpegFormatDecodesAsBgr)
{
  sensor_msgs::CompressedImage compressed = *km::encodeCompressedColor(colors(), "jpeg", 95);
  compressed.format = "jpeg";
  const sensor_msgs::ImagePtr decoded = km::decodeCompressedImage(compressed);
  EXPECT_EQ(decoded->encoding, enc::BGR8);
  EXPECT_NEAR(decoded->data[2], 200, 8);  // red is the third byte of BGR
}

TEST(CompressedImages, ClearErrorsForWhatItCannotRead)
{
  const auto message = [](const sensor_msgs::CompressedImage& compressed) -> std::string {
    try
    {
      km::decodeCompressedImage(compressed);
    }
    catch (const km::CompressedImageError& error)
    {
      return error.what();
    }
    return "";
  };
  sensor_msgs::CompressedImage rvl = *km::encodeCompressedDepth(millimetres());
  rvl.format = "16UC1; compressedDepth rvl";
  EXPECT_NE(message(rvl).find("not supported"), std::string::npos) << message(rvl);

  sensor_msgs::CompressedImage webp = *km::encodeCompressedColor(colors());
  webp.format = "rgb8; webp compressed bgr8";
  EXPECT_NE(message(webp).find("webp"), std::string::npos) << message(webp);

  sensor_msgs::CompressedImage garbage;
  garbage.format = "16UC1; compressedDepth png";
  garbage.data.assign(40, 7);
  EXPECT_NE(message(garbage).find("not an image"), std::string::npos) << message(garbage);
  garbage.data.assign(5, 7);
  EXPECT_NE(message(garbage).find("too short"), std::string::npos) << message(garbage);
  garbage.data.clear();
  EXPECT_NE(message(garbage).find("no data"), std::string::npos) << message(garbage);

  sensor_msgs::CompressedImage color_as_depth = *km::encodeCompressedColor(colors(), "png");
  color_as_depth.format = "rgb8; compressedDepth png";
  EXPECT_NE(message(color_as_depth).find("rgb8"), std::string::npos) << message(color_as_depth);

  sensor_msgs::Image bad = millimetres();
  bad.encoding = "yuv422";
  EXPECT_THROW(km::encodeCompressedDepth(bad), km::CompressedImageError);
  EXPECT_THROW(km::encodeCompressedColor(bad), km::CompressedImageError);
  sensor_msgs::Image short_image = colors();
  short_image.data.resize(10);
  EXPECT_THROW(km::encodeCompressedColor(short_image), km::CompressedImageError);
  EXPECT_THROW(km::encodeCompressedColor(colors(), "gif"), km::CompressedImageError);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
