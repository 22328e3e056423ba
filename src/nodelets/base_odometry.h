#pragma once
// The base's odometry from the camera's (REP-105): the odom frame is the base's pose at the
// odometry's (re)start, fixed then so that a mount found later does not move it, and the base
// moves by the camera's motion through the static base -> camera transform. ROS-free.
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/twist.h>

namespace kinect_mapping
{
class BaseOdometry
{
public:
  struct Pose
  {
    Isometry T_odom_base = Isometry::Identity();
    BodyTwist twist;
    bool twist_known = false;
  };

  /// The next frame starts the odom frame again.
  void reset()
  {
    origin_set_ = false;
    twist_.reset();
  }

  /// The base's pose and twist at the frame the odometry's `update` is of, the camera mounted at
  /// T_base_camera (the identity without a mount: the camera is the base).
  Pose update(const OdometryUpdate& update, double stamp, const Isometry& T_base_camera)
  {
    if (!origin_set_ || update.restarted)
    {
      T_odom_first_camera_ = T_base_camera;
      origin_set_ = true;
      twist_.reset();
    }
    Pose pose;
    pose.T_odom_base = orthonormalized(T_odom_first_camera_ * update.T_odom_camera * T_base_camera.inverse());
    pose.twist_known = twist_.update(stamp, pose.T_odom_base, update.tracked, &pose.twist);
    return pose;
  }

private:
  // The base's pose at the odometry's (re)start, in which the odometry's camera poses start at the
  // identity: T_odom_base = T_odom_first_camera * T_first_camera_camera * T_base_camera^-1.
  Isometry T_odom_first_camera_ = Isometry::Identity();
  bool origin_set_ = false;
  TwistEstimator twist_;
};
}  // namespace kinect_mapping
