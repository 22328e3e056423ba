// Camera odometry: registers each frame against the last keyframe (icp, fbr or fbr_icp) and
// publishes the odometry of the base (REP-105: nav_msgs/Odometry with pose and twist, and tf
// odom -> base_link, the base moved by the camera's motion through the static base -> camera
// transform), the registration's status and the registered clouds; ~reset restarts it at the
// identity. Frames stamped 0, repeated or out of order are dropped; the thresholds can change at
// run time (cfg/Odometry.cfg). /diagnostics tells whether it tracks, lost track or relocalizes.
#include <memory>
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <std_srvs/Trigger.h>

#include <kinect_mapping/ros/parameters.h>
#include <kinect_mapping/ros/reconfigure.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "base_odometry.h"
#include "odometry_inputs.h"
#include "odometry_outputs.h"
#include "static_transforms.h"
#include "throttled_warnings.h"
#include "tracking_monitor.h"

namespace kinect_mapping
{
class OdometryNodelet : public nodelet::Nodelet
{
protected:
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    const RosParameters parameters = renamedNodeletParameters(
        nh, pnh, "registration", [this](const std::string& renamed) { NODELET_WARN("%s", renamed.c_str()); });
    for (const std::string& problem : readOdometrySettings(parameters, &settings_)) NODELET_ERROR("%s", problem.c_str());
    odometry_ = std::make_unique<Odometry>(settings_);
    parameters.get("odom_frame", &odom_frame_);
    parameters.get("base_frame", &base_frame_);
    mount_ = std::make_unique<CameraMount>(
        getMTNodeHandle(), base_frame_, odom_frame_, [this](const std::string& found) { NODELET_INFO("%s", found.c_str()); },
        [this](const std::string& none) { KM_WARN_THROTTLED(warnings_, "mount", none); });
    // On the single-threaded queue, like the frames: a reset or a new threshold never lands in the middle of one.
    reset_service_ = pnh.advertiseService("reset", &OdometryNodelet::resetService, this);
    reconfigure_ = std::make_unique<Reconfigure<OdometryConfig, OdometrySettings>>(
        pnh, &mutex_, &settings_, readOdometrySettings, toConfig,
        [this](const std::string& problem) { NODELET_WARN("%s", problem.c_str()); },
        [this](const OdometrySettings& settings) { odometry_->setThresholds(settings); });
    outputs_ = std::make_unique<OdometryOutputs>(nh, parameters);
    inputs_ = std::make_unique<OdometryInputs>(
        nh, settings_.method != RegistrationMethod::Icp,
        [this](const auto& cloud, const auto& features) { process(cloud, features); });
    input_.setTopic(inputs_->topics());
    // The rolling shutter places each point in its image row: the depth camera's intrinsics.
    if (settings_.readout_time > 0.0)
      info_sub_ = nh.subscribe<sensor_msgs::CameraInfo>("depth/camera_info", 1, [this](const auto& info) {
        std::lock_guard<std::mutex> lock(mutex_);
        intrinsics_ = {static_cast<int>(info->width), static_cast<int>(info->height), info->K[0], info->K[4],
                       info->K[2], info->K[5]};
      });
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), odom_frame_);
    diagnostics_->add("tracking", [this, method = toString(settings_.method)](DiagnosticStatus& status) {
      input_.report(status);
      tracking_.report(status);
      status.add("method", method);
    });
  }

private:
  bool resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    odometry_->reset();
    base_.reset();
    NODELET_INFO("Odometry reset: the next frame starts at the identity");
    response.success = true;
    response.message = "odometry reset: the next frame starts at the identity";
    return true;
  }

  void process(const RosConstPtr<CloudNormal>& cloud, const kinect_mapping::FeaturesConstPtr& features_msg)
  {
    input_.received();
    const auto drop = [this](const std::string& reason) {
      input_.rejected(reason);
      tracking_.dropped();
    };
    if (cloud->size() < 3)
    {
      const std::string reason = "Skipping a cloud of " + std::to_string(cloud->size()) + " points";
      KM_WARN_THROTTLED(warnings_, "small cloud", reason);
      return drop(reason);
    }
    const ros::Time stamp = pcl_conversions::fromPCL(cloud->header.stamp);
    std::lock_guard<std::mutex> lock(mutex_);
    std::string warning;
    if (!beforeTheClock(stamp, &warning))
    {
      KM_WARN_THROTTLED(warnings_, "after the clock", warning);
      return drop(warning);
    }
    std::string error;
    OdometryFrame frame = toOdometryFrame(cloud, features_msg, &error);
    frame.intrinsics = intrinsics_;
    if (settings_.readout_time > 0.0 && !intrinsics_.valid())
      KM_WARN_THROTTLED(warnings_, "no camera_info",
                        "No camera_info on " + info_sub_.getTopic() + " yet: the rolling shutter is not compensated");
    if (!error.empty()) KM_WARN_THROTTLED(warnings_, "features", "Ignoring a Features message: " + error);
    const OdometryUpdate update = odometry_->track(frame);
    warning = stampWarning(update, frame.stamp);
    if (!warning.empty()) KM_WARN_THROTTLED(warnings_, toString(update.stamp_check.verdict), warning);
    if (update.dropped) return drop(warning);
    input_.accepted();
    Isometry T_base_camera;
    const bool mounted = mount_->lookup(cloud->header.frame_id, &T_base_camera);
    tracking_.update(update);
    if (update.restarted) NODELET_WARN("Time went backwards (%.3f s): odometry restarted at the identity", frame.stamp);
    const BaseOdometry::Pose pose = base_.update(update, frame.stamp, T_base_camera);
    for (const auto& tracking_warning : trackingWarnings(update, frame.stamp, settings_.method))
      KM_WARN_THROTTLED(warnings_, tracking_warning.first, tracking_warning.second);
    // The compensated cloud is a new one, never changed after this.
    const RosConstPtr<CloudNormal> registered =
        update.cloud && update.cloud != frame.cloud ? toBoost(update.cloud) : cloud;
    outputs_->publish(registered, odom_frame_, mounted ? base_frame_ : cloud->header.frame_id, settings_.method, update, pose);
  }

  // Before the subscribers, whose callbacks use them.
  RateMonitor input_{"input", "cloud"};
  TrackingMonitor tracking_;
  std::mutex mutex_;  // the odometry and its settings: frames, ~reset and reconfigure
  OdometrySettings settings_;
  std::unique_ptr<Odometry> odometry_;
  BaseOdometry base_;
  std::unique_ptr<Reconfigure<OdometryConfig, OdometrySettings>> reconfigure_;
  ThrottledWarnings warnings_;
  std::string odom_frame_ = "odom", base_frame_ = "base_link";
  std::unique_ptr<CameraMount> mount_;
  std::unique_ptr<OdometryOutputs> outputs_;
  ros::ServiceServer reset_service_;
  std::unique_ptr<OdometryInputs> inputs_;
  CameraIntrinsics intrinsics_{0, 0, 0.0, 0.0, 0.0, 0.0};  // the latest camera_info's (under mutex_)
  ros::Subscriber info_sub_;
  // Last, so that it stops first: its task uses the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};

// kinect_mapping/Registration, the former name of kinect_mapping/Odometry.
class RegistrationNodelet : public OdometryNodelet
{
  void onInit() override
  {
    NODELET_WARN("kinect_mapping/Registration is the former name of kinect_mapping/Odometry: load that one");
    OdometryNodelet::onInit();
  }
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::OdometryNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(kinect_mapping::RegistrationNodelet, nodelet::Nodelet)
