// Inserts registered keyframes into the voxel map on a worker thread, closes loops over them there
// (KeyframeMapper) and rebuilds the map from the corrected poses (MapAccumulator); publishes the
// merged cloud (latched, on a timer, only while subscribed), the keyframe path, tf map -> odom (the
// loop-closure correction) and the map's size on /diagnostics; saves the map and the trajectory,
// resets, pauses and resumes on request.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <future>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/SaveMap.h>
#include <kinect_mapping/SaveTrajectory.h>
#include <kinect_mapping/map_accumulator.h>
#include <kinect_mapping/map_io.h>
#include <kinect_mapping/resident_memory.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "function_callback.h"
#include "ros_parameters.h"
#include "static_transforms.h"

namespace kinect_mapping
{
namespace
{
bool tracked(const nav_msgs::Odometry& odom) { return odom.pose.covariance[0] < 1.0; }
}  // namespace

class MapAccumulatorNodelet : public nodelet::Nodelet
{
public:
  // The members are destroyed in an order that matters too: see their declarations.
  ~MapAccumulatorNodelet() override
  {
    if (service_spinner_) service_spinner_->stop();
  }

private:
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
    path_.header.frame_id = map_frame_;

    static_transforms_ = std::make_unique<StaticTransforms>(getMTNodeHandle());
    map_pub_ = nh.advertise<Cloud>("map_cloud", 1, true);
    path_pub_ = nh.advertise<nav_msgs::Path>("path", 1, true);
    diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 1);
    accumulator_ = std::make_unique<MapAccumulator>(settings, accumulatorCallbacks());
    // On the multi-threaded queue: map -> odom must keep pace with the odometry.
    tf_odom_sub_ = getMTNodeHandle().subscribe("odom", 10, &MapAccumulatorNodelet::publishMapToOdom, this);
    // The odometry and the keyframes on the single-threaded queue, in the order they were published.
    odom_sub_ = nh.subscribe("odom", 50, &MapAccumulatorNodelet::odomCallback, this);
    cloud_sub_ = nh.subscribe("keyframe_cloud", 10, &MapAccumulatorNodelet::keyframeCallback, this);
    // A service of another nodelet, called from this one's service thread (see resetService).
    registration_reset_ = nh.serviceClient<std_srvs::Trigger>("registration/reset");

    // The services on a queue and thread of this nodelet's own, not the manager's: ~reset waits
    // for the registration nodelet and for this one's single-threaded queue, and the manager's
    // threads serve those; and a save writes files that may be large.
    ros::NodeHandle services_nh = pnh;
    services_nh.setCallbackQueue(&service_queue_);
    services_ = {services_nh.advertiseService("save_map", &MapAccumulatorNodelet::saveMap, this),
                 services_nh.advertiseService("save_trajectory", &MapAccumulatorNodelet::saveTrajectory, this),
                 services_nh.advertiseService("reset", &MapAccumulatorNodelet::resetService, this),
                 services_nh.advertiseService("pause", &MapAccumulatorNodelet::pauseService, this),
                 services_nh.advertiseService("resume", &MapAccumulatorNodelet::resumeService, this)};
    service_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &service_queue_);
    service_spinner_->start();

    publish_timer_ = getMTNodeHandle().createTimer(ros::Duration(1.0 / publish_rate),
                                                   [this](const ros::TimerEvent&) { accumulator_->requestPublish(); });
    diagnostics_timer_ =
        getMTNodeHandle().createWallTimer(ros::WallDuration(1.0), &MapAccumulatorNodelet::publishDiagnostics, this);
    startLoadAndAutosave(pnh);
  }

  // path_ is only touched here: under the accumulator's lock (a clear and a keyframe's path are
  // published in the order they happened), and its stamp is written only on the worker, which
  // also publishes the map.
  MapAccumulatorCallbacks accumulatorCallbacks()
  {
    MapAccumulatorCallbacks callbacks;
    callbacks.cleared = [this] {
      path_.poses.clear();
      path_pub_.publish(path_);
    };
    callbacks.map_wanted = [this] { return map_pub_.getNumSubscribers() > 0; };
    callbacks.publish_map = [this](Cloud::Ptr cloud) {
      cloud->header.frame_id = map_frame_;
      pcl_conversions::toPCL(path_.header.stamp, cloud->header.stamp);
      map_pub_.publish(toBoost(cloud));
    };
    callbacks.loop_closed = [this](const AccumulatorLoopClosure& closure) {
      NODELET_INFO("Loop closed at keyframe %zu (%zu loops): map -> odom moved to %.3f m, %.2f deg; checks %.0f ms, "
                   "optimization %.1f ms",
                   closure.keyframe, closure.loops_closed, closure.T_map_odom.translation().norm(),
                   Eigen::AngleAxisd(closure.T_map_odom.linear()).angle() * 180.0 / M_PI, closure.check_ms,
                   closure.optimize_ms);
    };
    callbacks.relocalization = [this](const AccumulatorRelocalization& relocalization) {
      if (relocalization.started)
        NODELET_WARN("The odometry lost track and restarted before the keyframe at %.3f s: keyframes join only the "
                     "pose graph, not the map, until one closes a loop",
                     relocalization.stamp);
      else if (relocalization.by_loop_closure)
        NODELET_INFO("Relocalized by a loop closure at %.3f s: mapping resumes", relocalization.stamp);
      else
        NODELET_WARN("No loop closed since the odometry lost track, up to the keyframe at %.3f s: mapping resumes "
                     "from the odometry as it is",
                     relocalization.stamp);
    };
    callbacks.warning = [this](const std::string& message) { NODELET_WARN("%s", message.c_str()); };
    callbacks.rebuilt = [this](const AccumulatorRebuild& rebuild) {
      if (rebuild.success)
        NODELET_INFO("Map rebuilt from %zu corrected keyframes in %.2f s", rebuild.keyframes, rebuild.seconds);
      else
        NODELET_WARN("Map not rebuilt after the loop closure: %s", rebuild.error.c_str());
    };
    return callbacks;
  }

  // ~load_map (read on a thread of its own, not to hold up onInit and the manager) and the
  // periodic ~autosave (on the services' thread, like ~save_map).
  void startLoadAndAutosave(ros::NodeHandle& pnh)
  {
    std::string load_path;
    pnh.param<std::string>("load_map", load_path, "");
    pnh.param<std::string>("autosave_path", autosave_path_, "");
    double period = 0.0;
    pnh.param("autosave_period", period, 0.0);
    if (!load_path.empty())
    {
      prior_loaded_ = false;
      loading_ = std::async(std::launch::async, [this, load_path] { loadPrior(load_path); });
    }
    if (!std::isfinite(period) || period < 0.0)
    {
      NODELET_ERROR("~autosave_period must be 0 (off) or positive seconds, got %f: autosave is off", period);
      period = 0.0;
    }
    if (period > 0.0 && autosave_path_.empty())
      NODELET_ERROR("~autosave_period is %.1f s but ~autosave_path is empty: autosave is off", period);
    else if (period > 0.0 && !mapFileFormatFromPath(autosave_path_, &autosave_format_))
      NODELET_ERROR("~autosave_path '%s' must end in .pcd or .ply: autosave is off", autosave_path_.c_str());
    else if (period > 0.0)
    {
      ros::NodeHandle autosave_nh = pnh;
      autosave_nh.setCallbackQueue(&service_queue_);
      autosave_timer_ = autosave_nh.createWallTimer(ros::WallDuration(period), &MapAccumulatorNodelet::autosave, this);
      NODELET_INFO("Autosaving the map to %s every %.1f s", autosave_path_.c_str(), period);
    }
  }

  // The map of an earlier run: its points become confirmed voxels that mapping continues on.
  void loadPrior(const std::string& path)
  {
    const AccumulatorPrior prior = accumulator_->loadPrior(path);
    if (!prior.success)
      NODELET_ERROR("~load_map: %s; mapping starts from an empty map", prior.error.c_str());
    else
      NODELET_INFO("~load_map: %zu points (%zu voxels) from %s in %.2f s", prior.points, prior.voxels, path.c_str(),
                   prior.seconds);
    prior_loaded_ = true;
  }

  // Saves the map when it changed since the last autosave, atomically (a kill during the save
  // leaves the previous file). Not before ~load_map is in: the file may be the one being loaded.
  void autosave(const ros::WallTimerEvent&)
  {
    SaveResult result;
    if (!prior_loaded_ || !accumulator_->autosave(autosave_path_, autosave_format_, &result)) return;
    if (result.success)
      NODELET_DEBUG("autosave: %s", result.message.c_str());
    else
      NODELET_WARN_THROTTLE(60, "autosave failed: %s", result.message.c_str());
  }

  // map -> odom is the identity until loop closure corrects it; it is stamped like each odometry
  // message so that map -> camera can be looked up at every frame's time.
  void publishMapToOdom(const nav_msgs::OdometryConstPtr& odom)
  {
    geometry_msgs::TransformStamped transform = tf2::eigenToTransform(accumulator_->mapToOdom());
    transform.header.stamp = odom->header.stamp;
    transform.header.frame_id = map_frame_;
    transform.child_frame_id = odom->header.frame_id;
    tf_broadcaster_.sendTransform(transform);
  }

  void odomCallback(const nav_msgs::OdometryConstPtr& odom)
  {
    if (!last_odom_stamp_.isZero() && odom->header.stamp < last_odom_stamp_)
    {
      NODELET_WARN("Time went backwards (%.3f s after %.3f s): the map, the path and the trajectory restart",
                   odom->header.stamp.toSec(), last_odom_stamp_.toSec());
      accumulator_->clear();
      recent_odoms_.clear();
      unmatched_clouds_.clear();
      lost_since_keyframe_ = false;
    }
    last_odom_stamp_ = odom->header.stamp;
    recent_odoms_.push_back(odom);
    while (recent_odoms_.size() > 60) recent_odoms_.pop_front();
    if (tracked(*odom)) recordPose(*odom);
    matchKeyframes();
  }

  void keyframeCallback(const RosConstPtr<CloudNormal>& cloud)
  {
    if (camera_frame_.empty())
    {
      // The trajectory is of the camera, whose frame only the clouds name: record the poses that
      // came before.
      camera_frame_ = cloud->header.frame_id;
      for (const nav_msgs::OdometryConstPtr& odom : recent_odoms_)
        if (tracked(*odom)) recordPose(*odom);
    }
    // The registration nodelet publishes a keyframe's odometry just before its cloud; over a
    // network the cloud may come first and waits here for it.
    unmatched_clouds_.push_back(cloud);
    while (unmatched_clouds_.size() > 5) unmatched_clouds_.pop_front();
    matchKeyframes();
  }

  void matchKeyframes()
  {
    for (auto cloud = unmatched_clouds_.begin(); cloud != unmatched_clouds_.end();)
    {
      const ros::Time stamp = pcl_conversions::fromPCL((*cloud)->header.stamp);
      const auto odom = std::find_if(recent_odoms_.begin(), recent_odoms_.end(), [&](const nav_msgs::OdometryConstPtr& o) {
        return std::abs((o->header.stamp - stamp).toSec()) < 1e-6;
      });
      if (odom == recent_odoms_.end())
      {
        ++cloud;
        continue;
      }
      enqueue(*cloud, *odom);
      cloud = unmatched_clouds_.erase(cloud);
    }
  }

  void enqueue(const RosConstPtr<CloudNormal>& cloud, const nav_msgs::OdometryConstPtr& odom)
  {
    // An untracked keyframe: the odometry lost track and restarts from it, off by the motion it missed.
    if (!tracked(*odom))
    {
      lost_since_keyframe_ = true;
      return;
    }
    AccumulatorKeyframe keyframe;
    keyframe.after_tracking_loss = lost_since_keyframe_;
    keyframe.cloud = toPcl(cloud);
    keyframe.stamp = odom->header.stamp.toSec();
    // On the worker: waiting there for the mount holds up neither queue.
    keyframe.locate = [this, odom, camera_frame = cloud->header.frame_id](Isometry* T_odom_camera,
                                                                          Isometry* T_camera_path) {
      Isometry T_child_camera;
      if (!cameraPose(*odom, camera_frame, T_odom_camera, &T_child_camera, ros::WallDuration(1.0))) return false;
      *T_camera_path = T_child_camera.inverse();
      return true;
    };
    keyframe.inserted = [this, stamp = odom->header.stamp](const Trajectory& poses) { publishPath(poses, stamp); };
    const AccumulatorAdmission admission = accumulator_->add(std::move(keyframe));
    if (admission.queued) lost_since_keyframe_ = false;
    if (!admission.queued) NODELET_DEBUG("Paused: keyframe at %.3f s not inserted", odom->header.stamp.toSec());
    if (admission.dropped)
      NODELET_WARN_THROTTLE(10, "Map accumulator's pending keyframe queue is full (%zu keyframes wait for loop closure "
                            "and the map): dropped the oldest, at %.3f s (%zu dropped so far)",
                            accumulator_->settings().max_pending_keyframes, admission.dropped_stamp,
                            admission.dropped_total);
  }

  // T_odom_camera of a frame, from its odometry (of the base, or of the camera when it has no
  // mount), and the mount; waits up to `patience` for the static mount to arrive.
  bool cameraPose(const nav_msgs::Odometry& odom, const std::string& camera_frame, Isometry* T_odom_camera,
                  Isometry* T_child_camera, ros::WallDuration patience = ros::WallDuration(0))
  {
    Isometry T_odom_child;
    tf2::fromMsg(odom.pose.pose, T_odom_child);
    std::string error;
    const ros::WallTime deadline = ros::WallTime::now() + patience;
    while (!static_transforms_->lookup(odom.child_frame_id, camera_frame, T_child_camera, &error))
    {
      if (ros::WallTime::now() >= deadline || !ros::ok())
      {
        NODELET_WARN_THROTTLE(10, "No static tf %s -> %s (%s): %s", odom.child_frame_id.c_str(), camera_frame.c_str(),
                              error.c_str(), patience.isZero() ? "no trajectory pose" : "keyframe not inserted");
        return false;
      }
      ros::WallDuration(0.01).sleep();
    }
    *T_odom_camera = orthonormalized(T_odom_child * *T_child_camera);
    return T_odom_camera->matrix().allFinite();
  }

  void recordPose(const nav_msgs::Odometry& odom)
  {
    Isometry T_odom_camera, T_child_camera;
    if (camera_frame_.empty() || !cameraPose(odom, camera_frame_, &T_odom_camera, &T_child_camera)) return;
    accumulator_->recordPose(odom.header.stamp.toSec(), T_odom_camera);
  }

  // The path of the odometry's frame (the base) through the keyframes, at their corrected poses;
  // under the accumulator's lock (see accumulatorCallbacks).
  void publishPath(const Trajectory& poses, const ros::Time& stamp)
  {
    path_.header.stamp = stamp;
    path_.header.frame_id = map_frame_;
    path_.poses.resize(poses.size());
    for (size_t i = 0; i < poses.size(); ++i)
    {
      path_.poses[i].header.stamp.fromSec(poses[i].timestamp);
      path_.poses[i].header.frame_id = map_frame_;
      path_.poses[i].pose = tf2::toMsg(poses[i].pose);
    }
    path_pub_.publish(path_);
  }

  bool saveMap(SaveMap::Request& request, SaveMap::Response& response)
  {
    bool refused = false;
    const SaveResult result = accumulator_->saveMap(request.path, request.format, request.voxel_size, &refused);
    response.success = result.success;
    response.message = result.message;
    response.points = result.success ? result.count : 0;
    if (!refused) logSave("~save_map", result);
    return true;
  }

  bool saveTrajectory(SaveTrajectory::Request& request, SaveTrajectory::Response& response)
  {
    const SaveResult result = accumulator_->saveTrajectory(request.path);
    response.success = result.success;
    response.message = result.message;
    response.poses = result.success ? static_cast<uint32_t>(result.count) : 0;
    logSave("~save_trajectory", result);
    return true;
  }

  void logSave(const char* service, const SaveResult& result)
  {
    if (result.success)
      NODELET_INFO("%s: %s", service, result.message.c_str());
    else
      NODELET_WARN("%s failed: %s", service, result.message.c_str());
  }

  // Resets the odometry first (the registration nodelet's ~reset, which runs between two of its
  // frames), then clears the map on this nodelet's single-threaded queue, behind every keyframe of
  // the old odometry already delivered to it: none of those reaches the new map, and the first
  // frame after the reset (published a registration later) is the new map's first keyframe.
  bool resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    std::string odometry = "odometry reset";
    std_srvs::Trigger reset;
    if (!registration_reset_.waitForExistence(ros::Duration(1.0)))
      odometry = "odometry NOT reset: " + registration_reset_.getService() + " is not available";
    else if (!registration_reset_.call(reset) || !reset.response.success)
      odometry = "odometry NOT reset: " + registration_reset_.getService() + " failed " + reset.response.message;

    auto cleared = std::make_shared<std::promise<void>>();
    std::future<void> done = cleared->get_future();
    getNodeHandle().getCallbackQueue()->addCallback(boost::make_shared<FunctionCallback>([this, cleared] {
      accumulator_->clear();
      unmatched_clouds_.clear();
      recent_odoms_.clear();
      lost_since_keyframe_ = false;
      cleared->set_value();
    }));
    if (done.wait_for(std::chrono::seconds(10)) != std::future_status::ready)
    {
      response.message = odometry + "; the map was not cleared within 10 s";
      return true;
    }
    response.success = odometry == "odometry reset";
    response.message = "map cleared, " + odometry;
    NODELET_INFO("~reset: %s", response.message.c_str());
    return true;
  }

  bool pauseService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    const bool was = accumulator_->pause();
    response.success = true;
    response.message = was ? "already paused" : "paused: keyframes are tracked but not inserted";
    NODELET_INFO("~pause: %s", response.message.c_str());
    return true;
  }

  bool resumeService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    const bool was = accumulator_->resume();
    response.success = true;
    response.message = was ? "resumed: the next keyframe is inserted" : "not paused";
    NODELET_INFO("~resume: %s", response.message.c_str());
    return true;
  }

  void publishDiagnostics(const ros::WallTimerEvent&)
  {
    const MapAccumulatorStats stats = accumulator_->stats();
    const bool paused = accumulator_->paused();
    diagnostic_msgs::DiagnosticStatus status;
    status.name = getName() + ": map";
    status.hardware_id = map_frame_;
    status.level = paused ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK;
    status.message = paused ? "paused" : "mapping";
    const auto value = [&status](const std::string& key, const std::string& text) {
      diagnostic_msgs::KeyValue pair;
      pair.key = key;
      pair.value = text;
      status.values.push_back(pair);
    };
    using Count = std::pair<const char*, size_t>;
    for (const auto& [key, count] :
         {Count{"points", stats.points}, Count{"bytes", stats.bytes}, Count{"voxels", stats.voxels},
          Count{"keyframes", stats.keyframes}, Count{"loops_closed", stats.loops_closed},
          Count{"revisits", stats.revisits}, Count{"graph_keyframes", stats.graph_keyframes},
          Count{"loop_closure_bytes", stats.loop_closure_bytes}, Count{"keyframes_dropped", stats.keyframes_dropped}})
      value(key, std::to_string(count));
    value("leaf_size", std::to_string(accumulator_->settings().map.leaf_size));
    value("paused", paused ? "true" : "false");
    value("relocalizing", stats.relocalizing ? "true" : "false");
    value("resident_bytes", std::to_string(residentBytes()));
    auto array = boost::make_shared<diagnostic_msgs::DiagnosticArray>();
    array->header.stamp = ros::Time::now();
    array->status.push_back(status);
    diagnostics_pub_.publish(array);
  }

  // What the accumulator's worker uses (its callbacks, keyframe.locate): declared before it, so
  // destroyed after it has joined its worker.
  std::string map_frame_;
  std::unique_ptr<StaticTransforms> static_transforms_;
  ros::Publisher map_pub_, path_pub_, diagnostics_pub_;
  nav_msgs::Path path_;  // see accumulatorCallbacks()

  // Only on the single-threaded queue.
  std::string camera_frame_;  // the keyframes' frame: the trajectory is of it
  ros::Time last_odom_stamp_;
  std::deque<nav_msgs::OdometryConstPtr> recent_odoms_;
  std::deque<RosConstPtr<CloudNormal>> unmatched_clouds_;
  // The odometry restarted after losing track since the last keyframe queued.
  bool lost_since_keyframe_ = false;

  std::unique_ptr<MapAccumulator> accumulator_;

  // What calls the accumulator: declared after it, so destroyed before it.
  ros::CallbackQueue service_queue_;
  std::unique_ptr<ros::AsyncSpinner> service_spinner_;
  ros::Subscriber tf_odom_sub_, odom_sub_, cloud_sub_;
  ros::ServiceClient registration_reset_;
  std::vector<ros::ServiceServer> services_;
  ros::Timer publish_timer_;
  ros::WallTimer diagnostics_timer_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;

  // ~load_map and ~autosave.
  std::string autosave_path_;
  MapFileFormat autosave_format_ = MapFileFormat::Pcd;
  ros::WallTimer autosave_timer_;
  std::atomic<bool> prior_loaded_{true};
  // Last, so that it is destroyed first: its destructor waits for the loading thread, which uses
  // the members above.
  std::future<void> loading_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::MapAccumulatorNodelet, nodelet::Nodelet)
