#include <kinect_mapping/sim/path.h>

#include <cmath>

namespace kinect_mapping
{
namespace
{
constexpr double kDegToRad = M_PI / 180.0;

constexpr double kPathDuration = 30.0;
}  // namespace

double scriptedPathDuration() { return kPathDuration; }

Isometry scriptedCameraPose(double t_seconds)
{
  const double theta = 2.0 * M_PI * t_seconds / kPathDuration;
  const double radius_x = 1.2 + 0.15 * std::sin(3.0 * theta);
  const double radius_y = 0.85 + 0.1 * std::sin(2.0 * theta + 1.0);
  const Eigen::Vector3d position(radius_x * std::cos(theta), radius_y * std::sin(theta),
                                 1.35 + 0.08 * std::sin(2.0 * theta));
  // Looking roughly outwards, swaying in yaw and pitch like a hand-held sensor. Pitched down
  // enough that the floor fills the lower part of every view: a wall seen alone (with the
  // camera's height unconstrained) is what makes ICP slide.
  const double yaw = theta + 0.25 * std::sin(2.0 * theta) + 0.15 * std::sin(5.0 * theta);
  const double pitch = (-22.0 + 5.0 * std::sin(3.0 * theta + 0.5)) * kDegToRad;
  const double roll = 3.0 * std::sin(5.0 * theta) * kDegToRad;

  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d rotation;
  rotation << right, down, forward;
  Isometry pose = Isometry::Identity();
  pose.linear() = rotation * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}
}  // namespace kinect_mapping
