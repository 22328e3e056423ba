// Camera odometry: registers each frame against the last keyframe (icp, fbr or fbr_icp) and
// publishes the odometry of the base (REP-105: nav_msgs/Odometry and tf odom -> base_link, the
// base moved by the camera's motion through the static base -> camera transform), a status
// message and the registered clouds; ~reset restarts the odometry at the identity.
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
#include <std_srvs/Trigger.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/RegistrationStatus.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "feature_message.h"
#include "ros_parameters.h"
#include "static_transforms.h"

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
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    pnh.param("publish_tf", publish_tf_, true);
    static_transforms_ = std::make_unique<StaticTransforms>(getMTNodeHandle());
    // On the single-threaded queue, like the frames: a reset never lands in the middle of one.
    reset_service_ = pnh.advertiseService("reset", &RegistrationNodelet::resetService, this);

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

  bool resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    odometry_->reset();
    origin_set_ = false;
    NODELET_INFO("Odometry reset: the next frame starts at the identity");
    response.success = true;
    response.message = "odometry reset: the next frame starts at the identity";
    return true;
  }

  // The camera's mount on the base, T_base_camera; without one the camera is the base.
  bool cameraMount(const std::string& camera_frame, Isometry* T_base_camera)
  {
    std::string error;
    if (static_transforms_->lookup(base_frame_, camera_frame, T_base_camera, &error))
    {
      if (!mount_found_)
        NODELET_INFO("Camera mount %s -> %s found: odometry of %s in %s", base_frame_.c_str(), camera_frame.c_str(),
                     base_frame_.c_str(), odom_frame_.c_str());
      mount_found_ = true;
      return true;
    }
    NODELET_WARN_THROTTLE(10, "No static tf %s -> %s (%s): the camera is the base, odometry of %s in %s",
                          base_frame_.c_str(), camera_frame.c_str(), error.c_str(), camera_frame.c_str(),
                          odom_frame_.c_str());
    *T_base_camera = Isometry::Identity();
    return false;
  }

  void process(const RosConstPtr<CloudNormal>& cloud, const kinect_mapping::FeaturesConstPtr& features_msg)
  {
    if (cloud->size() < 3)
    {
      NODELET_WARN_THROTTLE(5, "Skipping a cloud of %zu points", cloud->size());
      return;
    }
    // Under the simulated clock, a frame stamped well after the clock is from before a jump back
    // (a looping bag) that the chain is still working off: its transforms would land in the
    // listeners' freshly cleared tf buffers, at stamps the new pass reaches again.
    const ros::Time stamp = pcl_conversions::fromPCL(cloud->header.stamp);
    if (ros::Time::isSimTime() && !ros::Time::now().isZero() && stamp > ros::Time::now() + ros::Duration(0.25))
    {
      NODELET_WARN_THROTTLE(5, "Dropping a frame at %.3f s, after the clock (%.3f s): from before the clock jumped back",
                            stamp.toSec(), ros::Time::now().toSec());
      return;
    }
    Isometry T_base_camera;
    const bool mounted = cameraMount(cloud->header.frame_id, &T_base_camera);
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
    // The odometry tracks the camera from its first pose; the odom frame is the base's first pose
    // (REP-105), fixed at a (re)start so that a mount found later does not move it.
    if (!origin_set_ || update.restarted)
    {
      T_odom_first_camera_ = T_base_camera;
      origin_set_ = true;
    }
    if (!update.tracked)
      NODELET_WARN_THROTTLE(2, "Frame at %.3f s not tracked, keeping the previous pose: %s", frame.stamp,
                            update.reason.c_str());

    std_msgs::Header header;
    pcl_conversions::fromPCL(cloud->header, header);
    const std::string child_frame = mounted ? base_frame_ : header.frame_id;
    const Isometry T_odom_child = orthonormalized(T_odom_first_camera_ * update.T_odom_camera * T_base_camera.inverse());
    publishStatus(header, update);
    publishOdometry(header, child_frame, T_odom_child, update.tracked);
    if (update.tracked)
    {
      registered_pub_.publish(cloud);
      if (update.keyframe) keyframe_pub_.publish(cloud);
    }
  }

  void publishOdometry(const std_msgs::Header& cloud_header, const std::string& child_frame,
                       const Isometry& T_odom_child, bool tracked)
  {
    auto odom = boost::make_shared<nav_msgs::Odometry>();
    odom->header.stamp = cloud_header.stamp;
    odom->header.frame_id = odom_frame_;
    odom->child_frame_id = child_frame;
    odom->pose.pose = tf2::toMsg(T_odom_child);
    // A lost frame's pose is only the last good one: say so with a huge covariance.
    const double variance = tracked ? 1e-4 : 1e6;
    for (int i = 0; i < 6; ++i) odom->pose.covariance[i * 7] = variance;
    odom_pub_.publish(odom);

    if (!publish_tf_) return;
    geometry_msgs::TransformStamped transform = tf2::eigenToTransform(T_odom_child);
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
  std::string odom_frame_, base_frame_;
  bool publish_tf_ = true;
  std::unique_ptr<StaticTransforms> static_transforms_;
  bool mount_found_ = false;
  // The base's pose at the odometry's (re)start, in which the odometry's camera poses start at the
  // identity: T_odom_base = T_odom_first_camera * T_first_camera_camera * T_base_camera^-1.
  Isometry T_odom_first_camera_ = Isometry::Identity();
  bool origin_set_ = false;
  ros::Publisher odom_pub_, status_pub_, registered_pub_, keyframe_pub_;
  ros::ServiceServer reset_service_;
  ros::Subscriber cloud_sub_;
  message_filters::Subscriber<CloudNormal> cloud_filter_;
  message_filters::Subscriber<kinect_mapping::Features> features_filter_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::RegistrationNodelet, nodelet::Nodelet)
