#pragma once
// A rigid transform from static_transform_publisher's "x y z yaw pitch roll" (m, rad), the
// convention of the launch files' base_to_camera and camera_frames.
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// rotation = Rz(yaw) * Ry(pitch) * Rx(roll), then the translation (x, y, z).
inline Isometry fromXyzYpr(double x, double y, double z, double yaw, double pitch, double roll)
{
  Isometry T = Isometry::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}
}  // namespace kinect_mapping
