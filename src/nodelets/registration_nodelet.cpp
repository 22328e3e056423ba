// Camera odometry: registers each frame against the last keyframe (icp, fbr or fbr_icp) and
// publishes the odometry of the base (REP-105: nav_msgs/Odometry with pose and twist, and tf
// odom -> base_link, the base moved by the camera's motion through the static base -> camera
// transform), a status message and the registered clouds; ~reset restarts the odometry at the
// identity. Frames stamped 0, repeated or out of order are dropped; the thresholds can change at
// run time (cfg/Registration.cfg). /diagnostics tells whether it tracks, lost track or
// restarted after a loss (relocalizing).
#include <memory>
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <kinect_mapping/ros/parameters.h>
#include <kinect_mapping/ros/reconfigure.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "base_odometry.h"
#include "feature_message.h"
#include "odometry_outputs.h"
#include "registration_inputs.h"
#include "static_transforms.h"
#include "throttled_warnings.h"
#include "tracking_monitor.h"

namespace kinect_mapping
{
class RegistrationNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    for (const std::string& problem : readOdometrySettings(RosParameters(pnh), &settings_)) NODELET_ERROR("%s", problem.c_str());
    odometry_ = std::make_unique<Odometry>(settings_);
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    mount_ = std::make_unique<CameraMount>(getMTNodeHandle(), base_frame_);
    // On the single-threaded queue, like the frames: a reset or a new threshold never lands in the middle of one.
    reset_service_ = pnh.advertiseService("reset", &RegistrationNodelet::resetService, this);
    reconfigure_ = std::make_unique<Reconfigure<RegistrationConfig, OdometrySettings>>(
        pnh, &mutex_, &settings_, readOdometrySettings, toConfig,
        [this](const std::string& problem) { NODELET_WARN("%s", problem.c_str()); },
        [this](const OdometrySettings& settings) { odometry_->setThresholds(settings); });
    outputs_ = std::make_unique<OdometryOutputs>(nh, pnh.param("publish_tf", true));
    inputs_ = std::make_unique<RegistrationInputs>(
        nh, settings_.method != RegistrationMethod::Icp,
        [this](const auto& cloud, const auto& features) { process(cloud, features); });
    input_.setTopic(inputs_->topics());
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), odom_frame_);
    diagnostics_->add("odometry", [this, method = toString(settings_.method)](DiagnosticStatus& status) {
      input_.report(status);
      tracking_.report(status);
      status.add("method", method);
    });
  }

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

  // The camera's mount on the base, T_base_camera; without one the camera is the base.
  bool cameraMount(const std::string& camera_frame, Isometry* T_base_camera)
  {
    bool first = false;
    std::string error;
    const bool found = mount_->lookup(camera_frame, T_base_camera, &first, &error);
    if (first)
      NODELET_INFO("Camera mount %s -> %s found: odometry of %s in %s", base_frame_.c_str(), camera_frame.c_str(),
                   base_frame_.c_str(), odom_frame_.c_str());
    if (!found)
      KM_WARN_THROTTLED(warnings_, "mount", "No static tf " + base_frame_ + " -> " + camera_frame + " (" + error +
                                                "): the camera is the base, odometry of " + camera_frame);
    return found;
  }

  void process(const RosConstPtr<CloudNormal>& cloud, const kinect_mapping::FeaturesConstPtr& features_msg)
  {
    input_.received();
    if (cloud->size() < 3)
    {
      const std::string reason = "Skipping a cloud of " + std::to_string(cloud->size()) + " points";
      input_.rejected(reason);
      tracking_.dropped();
      KM_WARN_THROTTLED(warnings_, "small cloud", reason);
      return;
    }
    const ros::Time stamp = pcl_conversions::fromPCL(cloud->header.stamp);
    std::lock_guard<std::mutex> lock(mutex_);
    std::string key, warning;
    const bool accepted = stamps_.check(stamp, &key, &warning);
    if (!warning.empty()) KM_WARN_THROTTLED(warnings_, key, warning);
    if (!accepted)
    {
      input_.rejected("frame dropped for its stamp " + std::to_string(stamp.toSec()) + " s (see the log)");
      return tracking_.dropped();
    }
    input_.accepted();
    Isometry T_base_camera;
    const bool mounted = cameraMount(cloud->header.frame_id, &T_base_camera);
    OdometryFrame frame;
    frame.stamp = stamp.toSec();
    frame.cloud = toPcl(cloud);
    std::string error;
    if (features_msg && !(frame.features = fromMessage(*features_msg, &error)))
      KM_WARN_THROTTLED(warnings_, "features", "Ignoring a Features message: " + error);

    const OdometryUpdate update = odometry_->track(frame);
    tracking_.update(update);
    if (update.restarted) NODELET_WARN("Time went backwards (%.3f s): odometry restarted at the identity", frame.stamp);
    const BaseOdometry::Pose pose = base_.update(update, frame.stamp, T_base_camera);
    for (const auto& tracking_warning : trackingWarnings(update, frame.stamp, settings_.method))
      KM_WARN_THROTTLED(warnings_, tracking_warning.first, tracking_warning.second);
    outputs_->publish(cloud, odom_frame_, mounted ? base_frame_ : cloud->header.frame_id, settings_.method, update, pose);
  }

  // Before the subscribers, whose callbacks use them.
  RateMonitor input_{"input", "cloud"};
  TrackingMonitor tracking_;
  std::mutex mutex_;  // the odometry, its settings and the stamps: frames, ~reset and reconfigure
  OdometrySettings settings_;
  std::unique_ptr<Odometry> odometry_;
  FrameStampGate stamps_;
  BaseOdometry base_;
  std::unique_ptr<Reconfigure<RegistrationConfig, OdometrySettings>> reconfigure_;
  ThrottledWarnings warnings_;
  std::string odom_frame_, base_frame_;
  std::unique_ptr<CameraMount> mount_;
  std::unique_ptr<OdometryOutputs> outputs_;
  ros::ServiceServer reset_service_;
  std::unique_ptr<RegistrationInputs> inputs_;
  // Last, so that it stops first: its task uses the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::RegistrationNodelet, nodelet::Nodelet)
