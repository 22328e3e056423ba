#pragma once
// Rendered RGB-D frames as the messages a Kinect driver publishes (openni2_launch's layout).
#include <cstring>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/simulated_scene.h>

namespace kinect_mapping
{
inline sensor_msgs::ImagePtr toDepthMessage(const RenderedFrame& frame, const std_msgs::Header& header)
{
  auto image = boost::make_shared<sensor_msgs::Image>();
  image->header = header;
  image->width = frame.width;
  image->height = frame.height;
  image->encoding = sensor_msgs::image_encodings::TYPE_16UC1;
  image->step = 2 * frame.width;
  image->data.resize(static_cast<size_t>(image->step) * frame.height);
  std::memcpy(image->data.data(), frame.depth_mm.data(), image->data.size());
  return image;
}

inline sensor_msgs::ImagePtr toColorMessage(const RenderedFrame& frame, const std_msgs::Header& header)
{
  auto image = boost::make_shared<sensor_msgs::Image>();
  image->header = header;
  image->width = frame.width;
  image->height = frame.height;
  image->encoding = sensor_msgs::image_encodings::RGB8;
  image->step = 3 * frame.width;
  image->data = frame.rgb;
  return image;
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
