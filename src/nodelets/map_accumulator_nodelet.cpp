// Inserts registered keyframes into the voxel map on a worker thread, closes loops over them there
// (KeyframeMapper) and rebuilds the map from the corrected poses (MapAccumulator); publishes the
// merged cloud (latched, on a timer, only while subscribed), the keyframe path, tf map -> odom (the
// loop-closure correction), the map's size and the odometry's rate on /diagnostics; saves the map and the trajectory,
// resets, pauses and resumes on request.
#include <memory>
#include <string>
#include <utility>

#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/map_accumulator.h>
#include <kinect_mapping/ros/parameters.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "camera_poses.h"
#include "keyframe_odometry_pairing.h"
#include "map_outputs.h"
#include "map_services.h"
#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
// The members are destroyed in an order that matters: see their declarations.
class MapAccumulatorNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    MapAccumulatorSettings settings;
    for (const std::string& problem : readVoxelMapSettings(RosParameters(pnh), &settings.map))
      NODELET_ERROR("%s", problem.c_str());
    for (const std::string& problem : readLoopClosureSettings(SectionParameters(RosParameters(pnh), "loop_closure"),
                                                              &settings.loop_closure))
      NODELET_ERROR("%s", problem.c_str());
    pnh.param<std::string>("map_frame", map_frame_, "map");
    double publish_rate = 1.0;
    pnh.param("publish_rate", publish_rate, 1.0);
    if (!(publish_rate > 0.0))
    {
      NODELET_ERROR("~publish_rate must be positive, got %f: using 1 Hz", publish_rate);
      publish_rate = 1.0;
    }

    camera_poses_ = std::make_unique<CameraPoses>(getMTNodeHandle(), getName());
    outputs_ = std::make_unique<MapOutputs>(nh, map_frame_, getName());
    accumulator_ = std::make_unique<MapAccumulator>(settings, outputs_->accumulatorCallbacks());
    pairing_ = std::make_unique<KeyframeOdometryPairing>(getName(), pairingCallbacks());
    // On the multi-threaded queue: map -> odom must keep pace with the odometry.
    tf_odom_sub_ = getMTNodeHandle().subscribe("odom", 10, &MapAccumulatorNodelet::publishMapToOdom, this);
    // The odometry and the keyframes on the single-threaded queue, in the order they were published.
    odom_sub_ = nh.subscribe("odom", 50, &KeyframeOdometryPairing::addOdometry, pairing_.get());
    cloud_sub_ = nh.subscribe("keyframe_cloud", 10, &KeyframeOdometryPairing::addKeyframe, pairing_.get());
    // ~reset clears the map and the pairing on the single-threaded queue (see MapServices::resetService).
    const auto clear = [this] {
      accumulator_->clear();
      pairing_->clear();
    };
    services_ = std::make_unique<MapServices>(nh, pnh, *accumulator_, nh.getCallbackQueue(), clear, getName());

    publish_timer_ = getMTNodeHandle().createTimer(ros::Duration(1.0 / publish_rate),
                                                   [this](const ros::TimerEvent&) { accumulator_->requestPublish(); });
    // The odometry, not the keyframes, tells whether the chain feeds the map: a camera at rest
    // makes no keyframe.
    odometry_input_.setTopic(nh.resolveName("odom"));
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), map_frame_);
    diagnostics_->add("map", [this](DiagnosticStatus& status) {
      odometry_input_.report(status);
      MapOutputs::reportMap(*accumulator_, status);
    });
    services_->startLoadAndAutosave(pnh);
  }

  // On the single-threaded queue, called by the pairing.
  KeyframeOdometryPairing::Callbacks pairingCallbacks()
  {
    KeyframeOdometryPairing::Callbacks callbacks;
    callbacks.restarted = [this] { accumulator_->clear(); };
    callbacks.tracked_pose = [this](const nav_msgs::Odometry& odom, const std::string& camera_frame,
                                    bool after_tracking_loss) {
      Isometry T_odom_camera, T_child_camera;
      if (camera_poses_->lookup(odom, camera_frame, &T_odom_camera, &T_child_camera))
        accumulator_->recordPose(odom.header.stamp.toSec(), T_odom_camera, after_tracking_loss);
    };
    callbacks.keyframe = [this](const RosConstPtr<CloudNormal>& cloud, const nav_msgs::OdometryConstPtr& odom,
                                bool after_tracking_loss) { return addKeyframe(cloud, odom, after_tracking_loss); };
    return callbacks;
  }

  // Hands a tracked keyframe to the accumulator; returns whether it was queued (not while paused).
  bool addKeyframe(const RosConstPtr<CloudNormal>& cloud, const nav_msgs::OdometryConstPtr& odom,
                   bool after_tracking_loss)
  {
    AccumulatorKeyframe keyframe;
    keyframe.after_tracking_loss = after_tracking_loss;
    keyframe.cloud = toPcl(cloud);
    keyframe.stamp = odom->header.stamp.toSec();
    // On the worker: waiting there for the mount holds up neither queue.
    keyframe.locate = [this, odom, camera_frame = cloud->header.frame_id](Isometry* T_odom_camera,
                                                                          Isometry* T_camera_path) {
      Isometry T_child_camera;
      if (!camera_poses_->lookup(*odom, camera_frame, T_odom_camera, &T_child_camera, ros::WallDuration(1.0)))
        return false;
      *T_camera_path = T_child_camera.inverse();
      return true;
    };
    keyframe.inserted = [this, stamp = odom->header.stamp](const Trajectory& poses) {
      outputs_->publishPath(poses, stamp);
    };
    const AccumulatorAdmission admission = accumulator_->add(std::move(keyframe));
    outputs_->reportAdmission(*accumulator_, admission, odom->header.stamp.toSec());
    return admission.queued;
  }

  // map -> odom is the identity until loop closure corrects it.
  void publishMapToOdom(const nav_msgs::OdometryConstPtr& odom)
  {
    odometry_input_.received();
    outputs_->publishMapToOdom(accumulator_->mapToOdom(), *odom);
  }

  // What the accumulator's worker uses (its callbacks, keyframe.locate): declared before it, so
  // destroyed after it has joined its worker.
  std::string map_frame_;
  std::unique_ptr<CameraPoses> camera_poses_;
  // Also used by the tf_odom_sub_ callback: destroyed after it.
  std::unique_ptr<MapOutputs> outputs_;

  RateMonitor odometry_input_{"input", "odometry message"};
  // Only on the single-threaded queue.
  std::unique_ptr<KeyframeOdometryPairing> pairing_;

  std::unique_ptr<MapAccumulator> accumulator_;

  // What calls the accumulator: declared after it, so destroyed before it.
  ros::Subscriber tf_odom_sub_, odom_sub_, cloud_sub_;
  ros::Timer publish_timer_;
  // Its task uses the accumulator and the monitor: destroyed before them.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
  // Last, so that it is destroyed first: its destructor stops the services' thread, then waits for
  // the ~load_map thread, before any member they use goes.
  std::unique_ptr<MapServices> services_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::MapAccumulatorNodelet, nodelet::Nodelet)
