#pragma once
// Rendered RGB-D frames as the messages a Kinect driver publishes (openni2_launch's layout).
#include <cstddef>
#include <cstring>
#include <limits>

#include <boost/make_shared.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/ros/image_conversions.h>
#include <kinect_mapping/sim/simulated_scene.h>

namespace kinect_mapping
{
inline sensor_msgs::ImagePtr toDepthMessage(const RenderedFrame& frame, const std_msgs::Header& header)
{
  return toImageMessage(header, sensor_msgs::image_encodings::TYPE_16UC1, frame.width, frame.height,
                        frame.depth_mm.data(), 2 * static_cast<size_t>(frame.width));
}

/// Depth in metres as 32FC1 (the TUM bags' layout), NaN where the sensor has no reading;
/// `value(i, metres)` decides each pixel's value (the fault bag's bad images).
template <typename Value>
sensor_msgs::ImagePtr toMetresMessage(const RenderedFrame& frame, const std_msgs::Header& header, const Value& value)
{
  auto image = boost::make_shared<sensor_msgs::Image>();
  image->header = header;
  image->width = frame.width;
  image->height = frame.height;
  image->encoding = sensor_msgs::image_encodings::TYPE_32FC1;
  image->step = sizeof(float) * frame.width;
  image->data.resize(static_cast<size_t>(image->step) * frame.height);
  float* out = reinterpret_cast<float*>(image->data.data());
  for (size_t i = 0; i < frame.depth_mm.size(); ++i)
    out[i] = value(i, frame.depth_mm[i] == 0 ? std::numeric_limits<float>::quiet_NaN() : frame.depth_mm[i] * 1e-3f);
  return image;
}

inline sensor_msgs::ImagePtr toMetresMessage(const RenderedFrame& frame, const std_msgs::Header& header)
{
  return toMetresMessage(frame, header, [](size_t, float metres) { return metres; });
}

inline sensor_msgs::ImagePtr toColorMessage(const RenderedFrame& frame, const std_msgs::Header& header)
{
  return toImageMessage(header, sensor_msgs::image_encodings::RGB8, frame.width, frame.height, frame.rgb.data(),
                        3 * static_cast<size_t>(frame.width));
}

/// A distortion-free pinhole camera_info.
inline sensor_msgs::CameraInfoPtr toCameraInfo(const CameraIntrinsics& k, const std_msgs::Header& header)
{
  auto info = boost::make_shared<sensor_msgs::CameraInfo>();
  info->header = header;
  info->width = k.width;
  info->height = k.height;
  info->distortion_model = "plumb_bob";
  info->D.assign(5, 0.0);
  info->K = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
  info->R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info->P = {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0};
  return info;
}

/// Stamps rounded to whole microseconds, the resolution PCL headers keep, so that tf published
/// with a cloud's stamp matches the image stamp exactly.
inline ros::Time microsecondStamp(double seconds)
{
  ros::Time stamp;
  stamp.fromNSec(static_cast<uint64_t>(std::llround(seconds * 1e6)) * 1000);
  return stamp;
}
}  // namespace kinect_mapping
