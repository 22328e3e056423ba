#pragma once
// The camera's pose in the odometry frame at a frame, for the map accumulator nodelet: from the
// frame's odometry (of the base, or of the camera when it has no mount) and the static mount.
#include <string>
#include <utility>

#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>

#include <kinect_mapping/types.h>

#include "static_transforms.h"

namespace kinect_mapping
{
class CameraPoses
{
public:
  /// Subscribes to /tf_static through `mt_nh` (see StaticTransforms); logs as the nodelet `name`.
  CameraPoses(const ros::NodeHandle& mt_nh, std::string name) : static_transforms_(mt_nh), name_(std::move(name)) {}

  /// T_odom_camera of a frame, from its odometry and the mount; waits up to `patience` for the
  /// static mount to arrive. Thread-safe: called on the single-threaded queue (the trajectory's
  /// poses) and on the accumulator's worker (a keyframe's, see AccumulatorKeyframe::locate).
  bool lookup(const nav_msgs::Odometry& odom, const std::string& camera_frame, Isometry* T_odom_camera,
              Isometry* T_child_camera, ros::WallDuration patience = ros::WallDuration(0))
  {
    Isometry T_odom_child;
    tf2::fromMsg(odom.pose.pose, T_odom_child);
    std::string error;
    const ros::WallTime deadline = ros::WallTime::now() + patience;
    while (!static_transforms_.lookup(odom.child_frame_id, camera_frame, T_child_camera, &error))
    {
      if (ros::WallTime::now() >= deadline || !ros::ok())
      {
        NODELET_WARN_THROTTLE(10, "No static tf %s -> %s (%s): %s", odom.child_frame_id.c_str(), camera_frame.c_str(),
                              error.c_str(), patience.isZero() ? "no trajectory pose" : "keyframe not inserted");
        return false;
      }
      ros::WallDuration(0.01).sleep();
    }
    *T_odom_camera = orthonormalized(T_odom_child * *T_child_camera);
    return T_odom_camera->matrix().allFinite();
  }

private:
  // For the NODELET_* macros: logs under the nodelet's name.
  const std::string& getName() const { return name_; }

  StaticTransforms static_transforms_;
  const std::string name_;
};
}  // namespace kinect_mapping
