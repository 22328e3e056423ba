#pragma once
// The static transforms (/tf_static only) that place the camera on the robot, for the nodelets
// that turn camera poses into base poses and back. Only static ones: the odometry moves the base
// by the camera's motion, which is only right for a camera that does not move on the robot; and a
// buffer without stamped data has nothing that a bag looping back in time could leave stale.
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include <ros/ros.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
class StaticTransforms
{
public:
  /// Subscribes to /tf_static through `nh` (the nodelet's multi-threaded handle, so that the
  /// mount arrives while a frame is in work).
  explicit StaticTransforms(ros::NodeHandle nh)
  {
    sub_ = nh.subscribe("/tf_static", 10, &StaticTransforms::callback, this);
  }

  /// T_target_source from the static transforms received so far (cached until the next arrives);
  /// false with the reason when they do not connect the two frames.
  bool lookup(const std::string& target, const std::string& source, Isometry* T_target_source,
              std::string* error = nullptr)
  {
    if (target == source)
    {
      *T_target_source = Isometry::Identity();
      return true;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const auto key = std::make_pair(target, source);
    const auto cached = cache_.find(key);
    if (cached != cache_.end())
    {
      *T_target_source = cached->second;
      return true;
    }
    try
    {
      *T_target_source = orthonormalized(tf2::transformToEigen(buffer_.lookupTransform(target, source, ros::Time(0))));
    }
    catch (const tf2::TransformException& exception)
    {
      if (error) *error = exception.what();
      return false;
    }
    cache_[key] = *T_target_source;
    return true;
  }

private:
  void callback(const tf2_msgs::TFMessageConstPtr& message)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const geometry_msgs::TransformStamped& transform : message->transforms)
      buffer_.setTransform(transform, "tf_static", true);
    cache_.clear();
  }

  std::mutex mutex_;
  tf2::BufferCore buffer_;
  std::map<std::pair<std::string, std::string>, Isometry> cache_;
  ros::Subscriber sub_;
};

/// The camera's mount on the base, T_base_camera, from the static transforms.
class CameraMount
{
public:
  using Log = std::function<void(const std::string&)>;
  /// `info` is told when the mount is first found, `warn` each time there is none.
  CameraMount(const ros::NodeHandle& nh, std::string base_frame, std::string odom_frame, Log info, Log warn)
    : transforms_(nh), base_frame_(std::move(base_frame)), odom_frame_(std::move(odom_frame)),
      info_(std::move(info)), warn_(std::move(warn))
  {
  }

  /// T_base_camera; false (and the identity: the camera is the base) when there is none.
  bool lookup(const std::string& camera_frame, Isometry* T_base_camera)
  {
    std::string error;
    if (transforms_.lookup(base_frame_, camera_frame, T_base_camera, &error))
    {
      if (!found_)
        info_("Camera mount " + base_frame_ + " -> " + camera_frame + " found: odometry of " + base_frame_ + " in " +
              odom_frame_);
      found_ = true;
      return true;
    }
    *T_base_camera = Isometry::Identity();
    warn_("No static tf " + base_frame_ + " -> " + camera_frame + " (" + error + "): the camera is the base, odometry of " +
          camera_frame);
    return false;
  }

private:
  StaticTransforms transforms_;
  std::string base_frame_, odom_frame_;
  Log info_, warn_;
  bool found_ = false;
};
}  // namespace kinect_mapping
