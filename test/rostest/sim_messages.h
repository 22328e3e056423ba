#pragma once
// Rendered frames of the simulated room as the messages a Kinect driver publishes.
#include <cstring>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/simulated_scene.h>

namespace kinect_mapping
{
namespace test
{
inline sensor_msgs::ImagePtr depthMessage(const RenderedFrame& frame, const ros::Time& stamp,
                                          const std::string& frame_id)
{
  auto image = boost::make_shared<sensor_msgs::Image>();
  image->header.stamp = stamp;
  image->header.frame_id = frame_id;
  image->width = frame.width;
  image->height = frame.height;
  image->encoding = sensor_msgs::image_encodings::TYPE_16UC1;
  image->step = 2 * frame.width;
  image->data.resize(image->step * frame.height);
  std::memcpy(image->data.data(), frame.depth_mm.data(), image->data.size());
  return image;
}

inline sensor_msgs::CameraInfoPtr cameraInfo(const CameraIntrinsics& k, const ros::Time& stamp,
                                             const std::string& frame_id)
{
  auto info = boost::make_shared<sensor_msgs::CameraInfo>();
  info->header.stamp = stamp;
  info->header.frame_id = frame_id;
  info->width = k.width;
  info->height = k.height;
  info->distortion_model = "plumb_bob";
  info->D.assign(5, 0.0);
  info->K = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
  info->R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info->P = {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0};
  return info;
}
}  // namespace test
}  // namespace kinect_mapping
