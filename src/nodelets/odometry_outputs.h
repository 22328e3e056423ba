#pragma once
// The odometry nodelet's outputs of a frame: odometry, status, tf odom -> base and the
// registered and key frames' clouds.
#include <string>

#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/parameters.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "base_odometry.h"
#include "odometry_messages.h"

namespace kinect_mapping
{
class OdometryOutputs
{
public:
  /// odom, registration_status, registered_cloud and keyframe_cloud of `nh`; tf unless the
  /// parameter publish_tf is false.
  OdometryOutputs(ros::NodeHandle nh, const ParameterSource& parameters)
  {
    parameters.get("publish_tf", &publish_tf_);
    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
    status_pub_ = nh.advertise<kinect_mapping::RegistrationStatus>("registration_status", 10);
    registered_pub_ = nh.advertise<CloudNormal>("registered_cloud", 2);
    keyframe_pub_ = nh.advertise<CloudNormal>("keyframe_cloud", 10);
  }

  /// The outputs of `cloud`, whose odometry `update` places `child_frame` at `pose` in `odom_frame`.
  void publish(const RosConstPtr<CloudNormal>& cloud, const std::string& odom_frame, const std::string& child_frame,
               RegistrationMethod method, const OdometryUpdate& update, const BaseOdometry::Pose& pose)
  {
    std_msgs::Header header;
    pcl_conversions::fromPCL(cloud->header, header);
    status_pub_.publish(toStatusMessage(header, odom_frame, method, update));
    const nav_msgs::OdometryPtr odom = toOdometryMessage(header, odom_frame, child_frame, pose.T_odom_base,
                                                         update.tracked, pose.twist, pose.twist_known);
    odom_pub_.publish(odom);
    if (publish_tf_)
    {
      geometry_msgs::TransformStamped transform = tf2::eigenToTransform(pose.T_odom_base);
      transform.header = odom->header;
      transform.child_frame_id = odom->child_frame_id;
      tf_broadcaster_.sendTransform(transform);
    }
    if (update.tracked) registered_pub_.publish(cloud);
    // A keyframe that is not tracked is the odometry's restart after losing track: the map
    // accumulator (its odometry says untracked) maps nothing of it, but relocalizes.
    if (update.keyframe) keyframe_pub_.publish(cloud);
  }

private:
  bool publish_tf_ = true;
  ros::Publisher odom_pub_, status_pub_, registered_pub_, keyframe_pub_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
};
}  // namespace kinect_mapping
