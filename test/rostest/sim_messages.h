#pragma once
// The tests publish rendered frames with the same conversions as the simulated camera nodelet.
#include <kinect_mapping/ros/simulated_frame_messages.h>

namespace kinect_mapping
{
namespace test
{
inline sensor_msgs::ImagePtr depthMessage(const RenderedFrame& frame, const ros::Time& stamp, const std::string& frame_id)
{
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = frame_id;
  return toDepthMessage(frame, header);
}

inline sensor_msgs::CameraInfoPtr cameraInfo(const CameraIntrinsics& k, const ros::Time& stamp, const std::string& frame_id)
{
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = frame_id;
  return toCameraInfo(k, header);
}
}  // namespace test
}  // namespace kinect_mapping
