// Inserts registered keyframes into the voxel map; publishes the merged cloud (latched, on a timer,
// only while subscribed), the keyframe path and tf map -> odom.
#include <mutex>

#include <geometry_msgs/TransformStamped.h>
#include <message_filters/subscriber.h>
#include <message_filters/synchronizer.h>
#include <message_filters/sync_policies/exact_time.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/shared_ptr_bridge.h>
#include <kinect_mapping/voxel_map.h>

#include "ros_parameters.h"

namespace kinect_mapping
{
class MapAccumulatorNodelet : public nodelet::Nodelet
{
  using SyncPolicy = message_filters::sync_policies::ExactTime<CloudNormal, nav_msgs::Odometry>;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    VoxelMapSettings settings;
    for (const std::string& problem : readVoxelMapSettings(RosParameters(pnh), &settings))
      NODELET_ERROR("%s", problem.c_str());
    map_ = std::make_unique<VoxelMap>(settings);
    pnh.param<std::string>("map_frame", map_frame_, "map");
    pnh.param("publish_rate", publish_rate_, 1.0);
    if (!(publish_rate_ > 0.0))
    {
      NODELET_ERROR("~publish_rate must be positive, got %f: using 1 Hz", publish_rate_);
      publish_rate_ = 1.0;
    }

    map_pub_ = nh.advertise<Cloud>("map_cloud", 1, true);
    path_pub_ = nh.advertise<nav_msgs::Path>("path", 1, true);
    // On the multi-threaded queue: map -> odom must keep pace with the odometry while the timer
    // is busy converting a large map.
    odom_sub_ = getMTNodeHandle().subscribe("odom", 10, &MapAccumulatorNodelet::odomCallback, this);
    cloud_filter_.subscribe(nh, "keyframe_cloud", 10);
    odom_filter_.subscribe(nh, "odom", 10);
    sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(10), cloud_filter_, odom_filter_);
    sync_->registerCallback(&MapAccumulatorNodelet::keyframeCallback, this);
    timer_ = nh.createTimer(ros::Duration(1.0 / publish_rate_), &MapAccumulatorNodelet::publishMap, this);
  }

  // map -> odom is the identity until loop closure corrects it; it is stamped like each odometry
  // message so that map -> camera can be looked up at every frame's time.
  void odomCallback(const nav_msgs::OdometryConstPtr& odom)
  {
    geometry_msgs::TransformStamped transform;
    transform.header.stamp = odom->header.stamp;
    transform.header.frame_id = map_frame_;
    transform.child_frame_id = odom->header.frame_id;
    transform.transform.rotation.w = 1.0;
    tf_broadcaster_.sendTransform(transform);
  }

  void keyframeCallback(const RosConstPtr<CloudNormal>& cloud, const nav_msgs::OdometryConstPtr& odom)
  {
    Isometry T_odom_camera;
    tf2::fromMsg(odom->pose.pose, T_odom_camera);
    if (!T_odom_camera.matrix().allFinite())
    {
      NODELET_WARN_THROTTLE(5, "Skipping a keyframe with a non-finite pose");
      return;
    }
    {
      std::lock_guard<std::mutex> lock(map_mutex_);
      map_->insert(*cloud, T_odom_camera);
      changed_ = true;
    }
    geometry_msgs::PoseStamped pose;
    pose.header.stamp = odom->header.stamp;
    pose.header.frame_id = map_frame_;
    pose.pose = odom->pose.pose;
    path_.header = pose.header;
    path_.poses.push_back(pose);
    path_pub_.publish(path_);
  }

  void publishMap(const ros::TimerEvent&)
  {
    if (map_pub_.getNumSubscribers() == 0) return;
    Cloud::Ptr cloud;
    {
      std::lock_guard<std::mutex> lock(map_mutex_);
      if (!changed_) return;
      cloud = map_->toCloud();
      changed_ = false;
    }
    cloud->header.frame_id = map_frame_;
    pcl_conversions::toPCL(path_.header.stamp, cloud->header.stamp);
    map_pub_.publish(toBoost(cloud));
  }

  std::unique_ptr<VoxelMap> map_;
  std::mutex map_mutex_;
  bool changed_ = false;
  std::string map_frame_;
  double publish_rate_ = 1.0;
  nav_msgs::Path path_;
  ros::Publisher map_pub_, path_pub_;
  ros::Subscriber odom_sub_;
  ros::Timer timer_;
  message_filters::Subscriber<CloudNormal> cloud_filter_;
  message_filters::Subscriber<nav_msgs::Odometry> odom_filter_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::MapAccumulatorNodelet, nodelet::Nodelet)
