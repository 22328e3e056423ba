#pragma once
// Pairs each keyframe cloud with the odometry message of its stamp, for the map accumulator
// nodelet; notices the odometry's time going backwards and the odometry losing track between
// keyframes.
#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <string>
#include <utility>

#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <pcl_conversions/pcl_conversions.h>

#include <kinect_mapping/frame_stamps.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// Whether the odometry tracked the frame: a lost one says so with a huge covariance.
inline bool tracked(const nav_msgs::Odometry& odom) { return odom.pose.covariance[0] < 1.0; }

/// Only on the single-threaded queue, where the odometry and the keyframes arrive in the order
/// they were published; so are its callbacks called.
class KeyframeOdometryPairing
{
public:
  struct Callbacks
  {
    /// Time went backwards: the map, the path and the trajectory restart.
    std::function<void()> restarted;
    /// A tracked frame's odometry, once the keyframes named the camera's frame: the trajectory is of
    /// it. `after_tracking_loss`: the odometry restarted since the last keyframe handed on.
    std::function<void(const nav_msgs::Odometry& odom, const std::string& camera_frame, bool after_tracking_loss)>
        tracked_pose;
    /// A keyframe with the odometry of its stamp, tracked; `after_tracking_loss` when the odometry
    /// restarted after losing track since the last keyframe queued. Returns whether it was queued.
    std::function<bool(const RosConstPtr<CloudNormal>& cloud, const nav_msgs::OdometryConstPtr& odom,
                       bool after_tracking_loss)>
        keyframe;
  };

  /// Logs as the nodelet `name`.
  KeyframeOdometryPairing(std::string name, Callbacks callbacks)
    : name_(std::move(name)), callbacks_(std::move(callbacks))
  {
  }

  /// The odometry's stamps follow the odometry's own policy (FrameStampMonitor): one stamped 0,
  /// repeated or a little out of order is dropped, time going back further restarts the map.
  void addOdometry(const nav_msgs::OdometryConstPtr& odom)
  {
    const StampCheck check = stamps_.check(odom->header.stamp.toSec());
    if (!check.accept)
    {
      NODELET_WARN_THROTTLE(5.0, "Dropping the odometry at %.3f s: %s", odom->header.stamp.toSec(), check.reason.c_str());
      return;
    }
    if (check.verdict == StampVerdict::Restart)
    {
      NODELET_WARN("Time went backwards (%.3f s, %s): the map, the path and the trajectory restart",
                   odom->header.stamp.toSec(), check.reason.c_str());
      callbacks_.restarted();
      clear();
    }
    recent_odoms_.push_back(odom);
    while (recent_odoms_.size() > 60) recent_odoms_.pop_front();
    if (tracked(*odom)) trackedPose(*odom);
    pair();
  }

  void addKeyframe(const RosConstPtr<CloudNormal>& cloud)
  {
    if (camera_frame_.empty())
    {
      // The trajectory is of the camera, whose frame only the clouds name: record the poses that
      // came before.
      camera_frame_ = cloud->header.frame_id;
      for (const nav_msgs::OdometryConstPtr& odom : recent_odoms_)
        if (tracked(*odom)) trackedPose(*odom);
    }
    // The odometry nodelet publishes a keyframe's odometry just before its cloud; over a
    // network the cloud may come first and waits here for it.
    unmatched_clouds_.push_back(cloud);
    while (unmatched_clouds_.size() > 5) unmatched_clouds_.pop_front();
    pair();
  }

  /// Forgets the odometry and the keyframes not paired yet, and the loss of tracking: the map was
  /// cleared. The camera's frame and the stamps seen stay.
  void clear()
  {
    recent_odoms_.clear();
    unmatched_clouds_.clear();
    lost_since_keyframe_ = false;
  }

private:
  // For the NODELET_* macros: logs under the nodelet's name.
  const std::string& getName() const { return name_; }

  void trackedPose(const nav_msgs::Odometry& odom)
  {
    if (!camera_frame_.empty()) callbacks_.tracked_pose(odom, camera_frame_, lost_since_keyframe_);
  }

  void pair()
  {
    for (auto cloud = unmatched_clouds_.begin(); cloud != unmatched_clouds_.end();)
    {
      const ros::Time stamp = pcl_conversions::fromPCL((*cloud)->header.stamp);
      const auto odom =
          std::find_if(recent_odoms_.begin(), recent_odoms_.end(), [&](const nav_msgs::OdometryConstPtr& o) {
            return std::abs((o->header.stamp - stamp).toSec()) < 1e-6;
          });
      if (odom == recent_odoms_.end())
      {
        ++cloud;
        continue;
      }
      paired(*cloud, *odom);
      cloud = unmatched_clouds_.erase(cloud);
    }
  }

  void paired(const RosConstPtr<CloudNormal>& cloud, const nav_msgs::OdometryConstPtr& odom)
  {
    // An untracked keyframe: the odometry lost track and restarts from it, off by the motion it missed.
    if (!tracked(*odom))
    {
      lost_since_keyframe_ = true;
      return;
    }
    if (callbacks_.keyframe(cloud, odom, lost_since_keyframe_)) lost_since_keyframe_ = false;
  }

  const std::string name_;
  const Callbacks callbacks_;
  std::string camera_frame_;  // the keyframes' frame: the trajectory is of it
  FrameStampMonitor stamps_;
  std::deque<nav_msgs::OdometryConstPtr> recent_odoms_;
  std::deque<RosConstPtr<CloudNormal>> unmatched_clouds_;
  // The odometry restarted after losing track since the last keyframe queued.
  bool lost_since_keyframe_ = false;
};
}  // namespace kinect_mapping
