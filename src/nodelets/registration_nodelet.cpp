// Camera odometry: registers each frame against the last keyframe (icp, fbr or fbr_icp) and
// publishes odometry, a status message, tf odom -> camera and the registered clouds.
#include <memory>

#include <geometry_msgs/TransformStamped.h>
#include <message_filters/subscriber.h>
#include <message_filters/synchronizer.h>
#include <message_filters/sync_policies/exact_time.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/RegistrationStatus.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "feature_message.h"
#include "ros_parameters.h"

namespace kinect_mapping
{
class RegistrationNodelet : public nodelet::Nodelet
{
  using SyncPolicy = message_filters::sync_policies::ExactTime<CloudNormal, kinect_mapping::Features>;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    OdometrySettings settings;
    for (const std::string& problem : readOdometrySettings(RosParameters(pnh), &settings)) NODELET_ERROR("%s", problem.c_str());
    odometry_ = std::make_unique<Odometry>(settings);
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param("publish_tf", publish_tf_, true);

    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
    status_pub_ = nh.advertise<kinect_mapping::RegistrationStatus>("registration_status", 10);
    registered_pub_ = nh.advertise<CloudNormal>("registered_cloud", 2);
    keyframe_pub_ = nh.advertise<CloudNormal>("keyframe_cloud", 10);

    if (settings.method == RegistrationMethod::Icp)
    {
      cloud_sub_ = nh.subscribe<CloudNormal>("cloud_downsampled", 2, [this](const RosConstPtr<CloudNormal>& cloud) {
        process(cloud, nullptr);
      });
      return;
    }
    cloud_filter_.subscribe(nh, "cloud_downsampled", 2);
    features_filter_.subscribe(nh, "features", 2);
    sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(5), cloud_filter_, features_filter_);
    sync_->registerCallback(&RegistrationNodelet::process, this);
  }

  void process(const RosConstPtr<CloudNormal>& cloud, const kinect_mapping::FeaturesConstPtr& features_msg)
  {
    if (cloud->size() < 3)
    {
      NODELET_WARN_THROTTLE(5, "Skipping a cloud of %zu points", cloud->size());
      return;
    }
    OdometryFrame frame;
    frame.stamp = pcl_conversions::fromPCL(cloud->header.stamp).toSec();
    frame.cloud = toPcl(cloud);
    if (features_msg)
    {
      std::string error;
      frame.features = fromMessage(*features_msg, &error);
      if (!frame.features) NODELET_WARN_THROTTLE(5, "Ignoring a Features message: %s", error.c_str());
    }

    const OdometryUpdate update = odometry_->track(frame);
    if (update.restarted)
      NODELET_WARN("Time went backwards (%.3f s): odometry restarted at the identity", frame.stamp);
    if (!update.tracked)
      NODELET_WARN_THROTTLE(2, "Frame at %.3f s not tracked, keeping the previous pose: %s", frame.stamp,
                            update.reason.c_str());

    std_msgs::Header header;
    pcl_conversions::fromPCL(cloud->header, header);
    publishStatus(header, update);
    publishOdometry(header, update);
    if (update.tracked)
    {
      registered_pub_.publish(cloud);
      if (update.keyframe) keyframe_pub_.publish(cloud);
    }
  }

  void publishOdometry(const std_msgs::Header& cloud_header, const OdometryUpdate& update)
  {
    auto odom = boost::make_shared<nav_msgs::Odometry>();
    odom->header.stamp = cloud_header.stamp;
    odom->header.frame_id = odom_frame_;
    odom->child_frame_id = cloud_header.frame_id;
    odom->pose.pose = tf2::toMsg(update.T_odom_camera);
    // A lost frame's pose is only the last good one: say so with a huge covariance.
    const double variance = update.tracked ? 1e-4 : 1e6;
    for (int i = 0; i < 6; ++i) odom->pose.covariance[i * 7] = variance;
    odom_pub_.publish(odom);

    if (!publish_tf_) return;
    geometry_msgs::TransformStamped transform = tf2::eigenToTransform(update.T_odom_camera);
    transform.header = odom->header;
    transform.child_frame_id = odom->child_frame_id;
    tf_broadcaster_.sendTransform(transform);
  }

  void publishStatus(const std_msgs::Header& cloud_header, const OdometryUpdate& update)
  {
    const RegistrationResult& r = update.registration;
    auto status = boost::make_shared<kinect_mapping::RegistrationStatus>();
    status->header.stamp = cloud_header.stamp;
    status->header.frame_id = odom_frame_;
    status->method = toString(odometry_->settings().method);
    status->converged = update.tracked;
    status->degenerate = r.degenerate;
    status->keyframe = update.keyframe;
    status->reason = update.reason;
    status->fitness = r.fitness;
    status->rms = r.rms;
    status->inliers = r.inliers;
    status->iterations = r.iterations;
    status->time_ms = r.time_ms;
    status->T_target_source = tf2::eigenToTransform(r.T_target_source).transform;
    status_pub_.publish(status);
  }

  std::unique_ptr<Odometry> odometry_;
  std::string odom_frame_;
  bool publish_tf_ = true;
  ros::Publisher odom_pub_, status_pub_, registered_pub_, keyframe_pub_;
  ros::Subscriber cloud_sub_;
  message_filters::Subscriber<CloudNormal> cloud_filter_;
  message_filters::Subscriber<kinect_mapping::Features> features_filter_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::RegistrationNodelet, nodelet::Nodelet)
