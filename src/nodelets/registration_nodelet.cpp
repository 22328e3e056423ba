// Camera odometry: registers each frame against the last keyframe (icp, fbr or fbr_icp) and
// publishes the odometry of the base (REP-105: nav_msgs/Odometry with pose and twist, and tf
// odom -> base_link, the base moved by the camera's motion through the static base -> camera
// transform), a status message and the registered clouds; ~reset restarts the odometry at the
// identity. Frames stamped 0, repeated or out of order are dropped; the thresholds can change at
// run time (cfg/Registration.cfg). /diagnostics tells whether it tracks, lost track or
// restarted after a loss (relocalizing).
#include <algorithm>
#include <cctype>
#include <memory>
#include <mutex>

#include <dynamic_reconfigure/server.h>
#include <message_filters/subscriber.h>
#include <message_filters/synchronizer.h>
#include <message_filters/sync_policies/exact_time.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/RegistrationConfig.h>
#include <kinect_mapping/frame_stamps.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "feature_message.h"
#include "nodelet_diagnostics.h"
#include "odometry_messages.h"
#include "reconfigure.h"
#include "ros_parameters.h"
#include "static_transforms.h"
#include "throttled_warnings.h"

namespace kinect_mapping
{
class RegistrationNodelet : public nodelet::Nodelet
{
  using SyncPolicy = message_filters::sync_policies::ExactTime<CloudNormal, kinect_mapping::Features>;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    for (const std::string& problem : readOdometrySettings(RosParameters(pnh), &settings_)) NODELET_ERROR("%s", problem.c_str());
    odometry_ = std::make_unique<Odometry>(settings_);
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    pnh.param("publish_tf", publish_tf_, true);
    static_transforms_ = std::make_unique<StaticTransforms>(getMTNodeHandle());
    // On the single-threaded queue, like the frames: a reset or a new threshold never lands in the middle of one.
    reset_service_ = pnh.advertiseService("reset", &RegistrationNodelet::resetService, this);
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<RegistrationConfig>>(pnh);
    reconfigure_->setCallback([this](RegistrationConfig& config, uint32_t) {
      std::lock_guard<std::mutex> lock(mutex_);
      // The server's first call brings the parameters the start read (and reported) already; every
      // call answers with the values in use, which the server writes to the parameter server.
      if (!first_reconfigure_)
      {
        OdometrySettings candidate = settings_;
        for (const std::string& problem : readOdometrySettings(requestParameters(config), &candidate))
          NODELET_WARN("dynamic_reconfigure rejected: %s", problem.c_str());
        settings_ = candidate;
        odometry_->setThresholds(settings_);
      }
      first_reconfigure_ = false;
      config.keyframe_translation = settings_.keyframe_translation;
      config.keyframe_rotation_deg = settings_.keyframe_rotation_deg;
      config.keyframe_min_fitness = settings_.keyframe_min_fitness;
      config.max_translation = settings_.max_translation;
      config.max_rotation_deg = settings_.max_rotation_deg;
      config.min_fitness = settings_.min_fitness;
      config.constant_velocity = settings_.constant_velocity;
      config.max_lost_frames = settings_.max_lost_frames;
      config.recover_with_fbr = settings_.recover_with_fbr;
    });

    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
    status_pub_ = nh.advertise<kinect_mapping::RegistrationStatus>("registration_status", 10);
    registered_pub_ = nh.advertise<CloudNormal>("registered_cloud", 2);
    keyframe_pub_ = nh.advertise<CloudNormal>("keyframe_cloud", 10);
    if (settings_.method == RegistrationMethod::Icp)
    {
      cloud_sub_ = nh.subscribe<CloudNormal>("cloud_downsampled", 2, [this](const RosConstPtr<CloudNormal>& cloud) {
        process(cloud, nullptr);
      });
      startDiagnostics();
      return;
    }
    cloud_filter_.subscribe(nh, "cloud_downsampled", 2);
    features_filter_.subscribe(nh, "features", 2);
    sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(5), cloud_filter_, features_filter_);
    sync_->registerCallback(&RegistrationNodelet::process, this);
    startDiagnostics();
  }

  void startDiagnostics()
  {
    std::string input = getNodeHandle().resolveName("cloud_downsampled");
    if (settings_.method != RegistrationMethod::Icp) input += " + " + getNodeHandle().resolveName("features");
    input_.setTopic(input);
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), getPrivateNodeHandle(), getName(), odom_frame_);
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
    twist_.reset();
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
    KM_WARN_THROTTLED(warnings_, "mount", "No static tf " + base_frame_ + " -> " + camera_frame + " (" + error +
                                              "): the camera is the base, odometry of " + camera_frame);
    *T_base_camera = Isometry::Identity();
    return false;
  }

  // Whether the frame at `stamp` is to be tracked, warning about what its stamp says.
  bool checkStamp(const ros::Time& stamp)
  {
    // Under the simulated clock, a frame stamped well after the clock is from before a jump back
    // (a looping bag) that the chain is still working off: its transforms would land in the
    // listeners' freshly cleared tf buffers, at stamps the new pass reaches again.
    if (ros::Time::isSimTime() && !ros::Time::now().isZero() && stamp > ros::Time::now() + ros::Duration(0.25))
    {
      KM_WARN_THROTTLED(warnings_, "after the clock", "Dropping a frame at " + std::to_string(stamp.toSec()) +
                                                          " s, after the clock: from before the clock jumped back");
      return false;
    }
    const StampCheck check = stamps_.check(stamp.toSec());
    if (check.verdict == StampVerdict::Ok || check.verdict == StampVerdict::Restart) return true;
    KM_WARN_THROTTLED(warnings_, toString(check.verdict),
                      (check.accept ? "Frame at " : "Dropping the frame at ") + std::to_string(stamp.toSec()) +
                          " s: " + check.reason);
    return check.accept;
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
    if (!checkStamp(stamp))
    {
      input_.rejected("frame dropped for its stamp " + std::to_string(stamp.toSec()) + " s (see the log)");
      tracking_.dropped();
      return;
    }
    input_.accepted();
    Isometry T_base_camera;
    const bool mounted = cameraMount(cloud->header.frame_id, &T_base_camera);
    OdometryFrame frame;
    frame.stamp = stamp.toSec();
    frame.cloud = toPcl(cloud);
    if (features_msg)
    {
      std::string error;
      frame.features = fromMessage(*features_msg, &error);
      if (!frame.features) KM_WARN_THROTTLED(warnings_, "features", "Ignoring a Features message: " + error);
    }

    const OdometryUpdate update = odometry_->track(frame);
    tracking_.update(update);
    if (update.restarted) NODELET_WARN("Time went backwards (%.3f s): odometry restarted at the identity", frame.stamp);
    // The odometry tracks the camera from its first pose; the odom frame is the base's first pose
    // (REP-105), fixed at a (re)start so that a mount found later does not move it.
    if (!origin_set_ || update.restarted)
    {
      T_odom_first_camera_ = T_base_camera;
      origin_set_ = true;
      twist_.reset();
    }
    // Throttled per kind of reason: its text without the numbers.
    std::string kind = update.reason;
    kind.erase(std::remove_if(kind.begin(), kind.end(), [](char c) { return std::isdigit(c) || c == '.'; }), kind.end());
    if (!update.tracked)
      KM_WARN_THROTTLED(warnings_, kind, "Frame at " + std::to_string(frame.stamp) +
                                                      " s not tracked, keeping the previous pose: " + update.reason);
    // A restart after a loss is where a user asks what to change: say what helps far-apart frames.
    if (!update.tracked && update.keyframe)
      KM_WARN_THROTTLED(warnings_, "lost track",
                        "Lost track: the odometry restarts from the frame at " + std::to_string(frame.stamp) +
                            " s. Frames far apart (hand-held motion, a low frame rate) track better with " +
                            (settings_.method == RegistrationMethod::FbrIcp ? std::string()
                                                                            : std::string("method:=fbr_icp and ")) +
                            "config:=$(rospack find kinect_mapping)/config/handheld.yaml");

    std_msgs::Header header;
    pcl_conversions::fromPCL(cloud->header, header);
    const std::string child_frame = mounted ? base_frame_ : header.frame_id;
    const Isometry T_odom_child = orthonormalized(T_odom_first_camera_ * update.T_odom_camera * T_base_camera.inverse());
    BodyTwist twist;
    const bool twist_known = twist_.update(frame.stamp, T_odom_child, update.tracked, &twist);
    status_pub_.publish(toStatusMessage(header, odom_frame_, settings_.method, update));
    const nav_msgs::OdometryPtr odom =
        toOdometryMessage(header, odom_frame_, child_frame, T_odom_child, update.tracked, twist, twist_known);
    odom_pub_.publish(odom);
    if (publish_tf_)
    {
      geometry_msgs::TransformStamped transform = tf2::eigenToTransform(T_odom_child);
      transform.header = odom->header;
      transform.child_frame_id = odom->child_frame_id;
      tf_broadcaster_.sendTransform(transform);
    }
    if (update.tracked) registered_pub_.publish(cloud);
    // A keyframe that is not tracked is the odometry's restart after losing track: the map
    // accumulator (its odometry says untracked) maps nothing of it, but relocalizes.
    if (update.keyframe) keyframe_pub_.publish(cloud);
  }

  // What /diagnostics says of the odometry's frames: its own lock, as the frames hold mutex_ while
  // they register.
  class TrackingMonitor
  {
  public:
    void dropped()
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++dropped_;
    }
    void update(const OdometryUpdate& update)
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++frames_;
      last_tracked_ = update.tracked;
      recovered_ += update.recovered;
      time_restarts_ += update.restarted;
      if (update.tracked)
      {
        consecutive_lost_ = 0;
        return;
      }
      ++lost_;
      ++consecutive_lost_;
      last_reason_ = update.reason;
      // An untracked keyframe: lost for max_lost_frames, the odometry restarts from this frame.
      if (update.keyframe)
      {
        ++loss_restarts_;
        last_loss_restart_ = ros::WallTime::now().toSec();
      }
    }
    /// tracking: tracked | lost (the last frame was not tracked) | relocalizing (tracked again, within
    /// kRelocalizing s of a restart after a loss: the map waits for a loop closure to place the new
    /// track) | waiting (no frame yet); WARN unless tracked.
    void report(DiagnosticStatus& status) const
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const double since_restart = ros::WallTime::now().toSec() - last_loss_restart_;
      std::string state = "tracked";
      if (frames_ == 0)
        state = "waiting";
      else if (!last_tracked_)
      {
        state = "lost";
        status.mergeSummary(DiagnosticStatus::WARN, "lost: " + std::to_string(consecutive_lost_) +
                                                        " frames not tracked: " + last_reason_);
      }
      else if (loss_restarts_ > 0 && since_restart < kRelocalizing)
      {
        state = "relocalizing";
        status.mergeSummary(DiagnosticStatus::WARN, "relocalizing: lost track and restarted " +
                                                        formatSeconds(since_restart) + " s ago");
      }
      else if (status.level == DiagnosticStatus::OK && status.message.rfind("idle", 0) != 0)
        status.message = "tracked; " + status.message;
      status.add("tracking", state);
      status.add("frames", std::to_string(frames_));
      status.add("frames_lost", std::to_string(lost_));
      status.add("consecutive_lost", std::to_string(consecutive_lost_));
      status.add("frames_dropped", std::to_string(dropped_));
      status.add("frames_recovered", std::to_string(recovered_));
      status.add("loss_restarts", std::to_string(loss_restarts_));
      status.add("time_restarts", std::to_string(time_restarts_));
      if (!last_reason_.empty()) status.add("last_lost_reason", last_reason_);
    }

  private:
    static constexpr double kRelocalizing = 5.0;
    mutable std::mutex mutex_;
    size_t frames_ = 0, lost_ = 0, consecutive_lost_ = 0, dropped_ = 0, recovered_ = 0, loss_restarts_ = 0,
           time_restarts_ = 0;
    bool last_tracked_ = false;
    double last_loss_restart_ = 0.0;
    std::string last_reason_;
  };

  // Before the subscribers, whose callbacks use them.
  RateMonitor input_{"input", "cloud"};
  TrackingMonitor tracking_;
  std::mutex mutex_;  // the odometry, its settings and the stamps: frames, ~reset and reconfigure
  OdometrySettings settings_;
  std::unique_ptr<Odometry> odometry_;
  FrameStampMonitor stamps_;
  TwistEstimator twist_;
  bool first_reconfigure_ = true;
  std::unique_ptr<dynamic_reconfigure::Server<RegistrationConfig>> reconfigure_;
  ThrottledWarnings warnings_;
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
  // Last, so that it stops first: its task uses the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::RegistrationNodelet, nodelet::Nodelet)
