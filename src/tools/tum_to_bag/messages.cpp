#include "messages.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/ros/image_conversions.h>

namespace kinect_mapping
{
namespace tum_to_bag
{
sensor_msgs::CameraInfo makeCameraInfo(const Camera& camera, int width, int height, const std_msgs::Header& header)
{
  sensor_msgs::CameraInfo info;
  info.header = header;
  info.width = static_cast<uint32_t>(width);
  info.height = static_cast<uint32_t>(height);
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);
  info.K = {camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

sensor_msgs::ImagePtr makeDepthImage(const Image16& raw, const Camera& camera, const std::string& encoding,
                                     const std_msgs::Header& header)
{
  const size_t pixels = raw.data.size();
  if (encoding == "32FC1")
  {
    std::vector<float> out(pixels);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (size_t i = 0; i < pixels; ++i)
      out[i] = (raw.data[i] == 0 || raw.data[i] == 65535) ? nan : static_cast<float>(raw.data[i] / camera.depth_scale);
    return toImageMessage(header, sensor_msgs::image_encodings::TYPE_32FC1, raw.width, raw.height, out.data(),
                          raw.width * sizeof(float));
  }
  std::vector<uint16_t> out(pixels);
  const double to_mm = 1000.0 / camera.depth_scale;
  for (size_t i = 0; i < pixels; ++i)
  {
    if (raw.data[i] == 0 || raw.data[i] == 65535)
    {
      out[i] = 0;
      continue;
    }
    const double mm = std::round(raw.data[i] * to_mm);
    // Depth beyond 65.5 m cannot be stored in millimetres; such a reading is no reading.
    out[i] = mm >= 65535.0 ? 0 : static_cast<uint16_t>(std::max(mm, 1.0));
  }
  return toImageMessage(header, sensor_msgs::image_encodings::TYPE_16UC1, raw.width, raw.height, out.data(),
                        raw.width * sizeof(uint16_t));
}

sensor_msgs::ImagePtr makeColorImage(const Image8& rgb, const std_msgs::Header& header)
{
  return toImageMessage(header, sensor_msgs::image_encodings::RGB8, rgb.width, rgb.height, rgb.data.data(),
                        rgb.width * 3);
}

geometry_msgs::TransformStamped makeTransform(const StampedPose& pose, const std::string& parent,
                                              const std::string& child)
{
  geometry_msgs::TransformStamped transform;
  transform.header.stamp = ros::Time(pose.timestamp);
  transform.header.frame_id = parent;
  transform.child_frame_id = child;
  const Eigen::Vector3d t = pose.pose.translation();
  const Eigen::Quaterniond q(pose.pose.rotation());
  transform.transform.translation.x = t.x();
  transform.transform.translation.y = t.y();
  transform.transform.translation.z = t.z();
  transform.transform.rotation.x = q.x();
  transform.transform.rotation.y = q.y();
  transform.transform.rotation.z = q.z();
  transform.transform.rotation.w = q.w();
  return transform;
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
