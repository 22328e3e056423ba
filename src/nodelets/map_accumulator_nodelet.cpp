// Inserts registered keyframes into the voxel map on a worker thread, closes loops over them there
// (KeyframeMapper) and rebuilds the map from the corrected poses; publishes the merged cloud
// (latched, on a timer, only while subscribed), the keyframe path, tf map -> odom (the loop-closure
// correction) and the map's size on /diagnostics; saves the map and the trajectory, resets, pauses and resumes on request.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <future>
#include <mutex>
#include <thread>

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
#include <kinect_mapping/keyframe_mapper.h>
#include <kinect_mapping/map_io.h>
#include <kinect_mapping/resident_memory.h>
#include <kinect_mapping/shared_ptr_bridge.h>
#include <kinect_mapping/thread_priority.h>
#include <kinect_mapping/voxel_map.h>

#include "ros_parameters.h"
#include "static_transforms.h"

namespace kinect_mapping
{
namespace
{
// A function as a callback of a ros::CallbackQueue.
class FunctionCallback : public ros::CallbackInterface
{
public:
  explicit FunctionCallback(std::function<void()> function) : function_(std::move(function)) {}
  CallResult call() override
  {
    function_();
    return Success;
  }

private:
  std::function<void()> function_;
};

bool tracked(const nav_msgs::Odometry& odom) { return odom.pose.covariance[0] < 1.0; }

// Frames in which the camera moved less add no pose to the trajectory: a camera standing still
// must not grow memory with time. Well below the odometry's jitter on a moving camera.
constexpr double kTrajectoryMinTranslation = 1e-3;  // m
constexpr double kTrajectoryMinRotation = 1e-3;     // rad

// Keyframes waiting for the worker at most: each holds its cloud (a few MB). When loop closure or a
// rebuild falls behind the keyframes, the oldest waiting one is dropped (the odometry still links
// the ones around it), rather than memory growing with the backlog.
constexpr size_t kMaxPendingKeyframes = 4;

// The worker's nice value above the manager's.
constexpr int kWorkerNiceIncrement = 10;
}  // namespace

class MapAccumulatorNodelet : public nodelet::Nodelet
{
public:
  ~MapAccumulatorNodelet() override
  {
    if (service_spinner_) service_spinner_->stop();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    work_.notify_all();
    if (worker_.joinable()) worker_.join();
  }

private:
  // A keyframe waiting for the worker: its cloud and the pose of the frame its odometry is of.
  struct PendingKeyframe
  {
    RosConstPtr<CloudNormal> cloud;
    nav_msgs::OdometryConstPtr odom;
  };

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    VoxelMapSettings settings;
    for (const std::string& problem : readVoxelMapSettings(RosParameters(pnh), &settings))
      NODELET_ERROR("%s", problem.c_str());
    map_ = std::make_unique<VoxelMap>(settings);
    LoopClosureSettings loop_closure;
    for (const std::string& problem :
         readLoopClosureSettings(SectionParameters(RosParameters(pnh), "loop_closure"), &loop_closure))
      NODELET_ERROR("%s", problem.c_str());
    mapper_ = std::make_unique<KeyframeMapper>(loop_closure);
    pnh.param<std::string>("map_frame", map_frame_, "map");
    pnh.param("publish_rate", publish_rate_, 1.0);
    if (!(publish_rate_ > 0.0))
    {
      NODELET_ERROR("~publish_rate must be positive, got %f: using 1 Hz", publish_rate_);
      publish_rate_ = 1.0;
    }
    path_.header.frame_id = map_frame_;

    static_transforms_ = std::make_unique<StaticTransforms>(getMTNodeHandle());
    map_pub_ = nh.advertise<Cloud>("map_cloud", 1, true);
    path_pub_ = nh.advertise<nav_msgs::Path>("path", 1, true);
    diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 1);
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

    worker_ = std::thread(&MapAccumulatorNodelet::work, this);
    publish_timer_ = getMTNodeHandle().createTimer(ros::Duration(1.0 / publish_rate_), [this](const ros::TimerEvent&) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        publish_requested_ = true;
      }
      work_.notify_all();
    });
    diagnostics_timer_ =
        getMTNodeHandle().createWallTimer(ros::WallDuration(1.0), &MapAccumulatorNodelet::publishDiagnostics, this);
    startLoadAndAutosave(pnh);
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
    Cloud cloud;
    std::string error;
    const ros::WallTime start = ros::WallTime::now();
    if (!loadCloud(path, &cloud, &error))
      NODELET_ERROR("~load_map: %s; mapping starts from an empty map", error.c_str());
    else
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const size_t voxels = map_->insertPrior(cloud);
      changed_ = true;
      updateStats();
      NODELET_INFO("~load_map: %zu points (%zu voxels) from %s in %.2f s", cloud.size(), voxels, path.c_str(),
                   (ros::WallTime::now() - start).toSec());
    }
    prior_loaded_ = true;
  }

  // Saves the map when it changed since the last autosave, atomically (a kill during the save
  // leaves the previous file). Not before ~load_map is in: the file may be the one being loaded.
  void autosave(const ros::WallTimerEvent&)
  {
    if (!prior_loaded_) return;
    Cloud::Ptr cloud;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const std::array<size_t, 3> state = {static_cast<size_t>(generation_), map_->keyframes().size(), map_->size()};
      if (state == autosaved_state_) return;
      autosaved_state_ = state;
      cloud = map_->toCloud();
    }
    const SaveResult result = saveCloudAtomically(*cloud, autosave_path_, autosave_format_);
    if (result.success)
      NODELET_DEBUG("autosave: %s", result.message.c_str());
    else
      NODELET_WARN_THROTTLE(60, "autosave failed: %s", result.message.c_str());
  }

  Isometry mapToOdom()
  {
    std::lock_guard<std::mutex> lock(correction_mutex_);
    return T_map_odom_;
  }

  // map -> odom is the identity until loop closure corrects it; it is stamped like each odometry
  // message so that map -> camera can be looked up at every frame's time.
  void publishMapToOdom(const nav_msgs::OdometryConstPtr& odom)
  {
    geometry_msgs::TransformStamped transform = tf2::eigenToTransform(mapToOdom());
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
      clearMap();
      recent_odoms_.clear();
      unmatched_clouds_.clear();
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
    if (!tracked(*odom)) return;
    if (paused_)
    {
      NODELET_DEBUG("Paused: keyframe at %.3f s not inserted", odom->header.stamp.toSec());
      return;
    }
    size_t dropped = 0;
    double dropped_stamp = 0.0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_.push_back({cloud, odom});
      while (pending_.size() > kMaxPendingKeyframes)
      {
        dropped_stamp = pending_.front().odom->header.stamp.toSec();
        pending_.pop_front();
        dropped = ++keyframes_dropped_;
      }
    }
    work_.notify_all();
    if (dropped > 0)
      NODELET_WARN_THROTTLE(10, "Map accumulator's pending keyframe queue is full (%zu keyframes wait for loop closure "
                            "and the map): dropped the oldest, at %.3f s (%zu dropped so far)",
                            kMaxPendingKeyframes, dropped_stamp, dropped);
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
    std::lock_guard<std::mutex> lock(mutex_);
    if (!odometry_trajectory_.empty())
    {
      const Isometry step = odometry_trajectory_.back().pose.inverse() * T_odom_camera;
      if (step.translation().norm() < kTrajectoryMinTranslation &&
          Eigen::AngleAxisd(step.linear()).angle() < kTrajectoryMinRotation)
        return;
    }
    odometry_trajectory_.push_back({odom.header.stamp.toSec(), T_odom_camera});
  }

  // The worker: inserts keyframes and converts the map for publishing, off the callback queues.
  void work()
  {
    // Loop closure and rebuilds take the CPU the odometry leaves: on a loaded machine the
    // keyframe queue overflows (counted, warned) rather than the odometry falling behind the camera.
    std::string error;
    if (!lowerThreadPriority(kWorkerNiceIncrement, &error))
      NODELET_WARN("Map accumulator's worker keeps the normal priority: %s", error.c_str());
    std::unique_lock<std::mutex> lock(mutex_);
    while (true)
    {
      work_.wait(lock, [this] { return stopping_ || !pending_.empty() || publish_requested_; });
      if (stopping_) return;
      if (!pending_.empty())
      {
        const PendingKeyframe keyframe = pending_.front();
        pending_.pop_front();
        const uint64_t generation = generation_;
        lock.unlock();
        insert(keyframe, generation);
        releaseFreeMemory();
        lock.lock();
        continue;
      }
      publish_requested_ = false;
      if (!changed_ || map_pub_.getNumSubscribers() == 0) continue;
      changed_ = false;
      const Cloud::Ptr cloud = map_->toCloud();
      const ros::Time stamp = path_.header.stamp;
      lock.unlock();
      cloud->header.frame_id = map_frame_;
      pcl_conversions::toPCL(stamp, cloud->header.stamp);
      map_pub_.publish(toBoost(cloud));
      lock.lock();
    }
  }

  void insert(const PendingKeyframe& keyframe, uint64_t generation)
  {
    const std::string& camera_frame = keyframe.cloud->header.frame_id;
    Isometry T_odom_camera, T_child_camera;
    if (!cameraPose(*keyframe.odom, camera_frame, &T_odom_camera, &T_child_camera, ros::WallDuration(1.0))) return;
    const double stamp = keyframe.odom->header.stamp.toSec();
    // A reset (generation_) clears the mapper here, before the first keyframe of the new map.
    if (generation != mapper_generation_)
    {
      std::lock_guard<std::mutex> lock(mapper_mutex_);
      mapper_->clear();
      mapper_generation_ = generation;
    }
    bool in_map = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // A reset while this keyframe waited for its mount: it belongs to the map before.
      if (generation != generation_) return;
      // A revisit of a place the map covers joins only the pose graph: memory grows with the
      // explored volume, not with the time spent in it.
      const RevisitCheck revisit = mapper_->revisit(*map_, *keyframe.cloud, T_odom_camera);
      if (!revisit.revisit)
      {
        if (!map_->insertKeyframe(*keyframe.cloud, mapper_->T_map_camera(T_odom_camera), stamp)) return;
        in_map = true;
        changed_ = true;
      }
      else
        ++revisits_;
      updateStats();
    }
    // Off the map's lock: verifying a loop (FBR and ICP) takes a fraction of a second.
    std::unique_lock<std::mutex> mapper_lock(mapper_mutex_);
    const LoopClosureUpdate update =
        mapper_->addKeyframe(toPcl(keyframe.cloud), T_odom_camera, stamp, nullptr, in_map);
    mapper_lock.unlock();
    mapper_bytes_ = mapper_->bytes();
    graph_keyframes_ = mapper_->size();
    if (update.loops_closed > 0)
    {
      const Isometry correction = mapper_->T_map_odom();
      {
        std::lock_guard<std::mutex> lock(correction_mutex_);
        T_map_odom_ = correction;
      }
      loops_ = mapper_->loopsClosed();
      NODELET_INFO("Loop closed at keyframe %zu (%zu loops): map -> odom moved to %.3f m, %.2f deg; checks %.0f ms, "
                   "optimization %.1f ms",
                   mapper_->size() - 1, mapper_->loopsClosed(), correction.translation().norm(),
                   Eigen::AngleAxisd(correction.linear()).angle() * 180.0 / M_PI, update.check_ms, update.optimize_ms);
      rebuild(generation);
    }
    publishPath(generation, T_child_camera.inverse(), keyframe.odom->header.stamp);
  }

  // Rebuilds a copy of the map at the corrected poses without holding the map's lock (saving,
  // publishing and the callbacks carry on meanwhile), then swaps it in.
  void rebuild(uint64_t generation)
  {
    VoxelMap copy(map_->settings());
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (generation != generation_ || !mapper_->rebuildNeeded(*map_)) return;
      // The keyframes' points are shared, not copied; the voxels are made anew.
      copy = map_->withoutVoxels();
    }
    const ros::WallTime start = ros::WallTime::now();
    std::string error;
    if (!copy.rebuild(mapper_->mapPoses(), &error))
    {
      NODELET_WARN("Map not rebuilt after the loop closure: %s", error.c_str());
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    // Reset or given a prior meanwhile: the copy is of a map that is gone.
    if (generation != generation_ || copy.keyframes().size() != map_->keyframes().size() ||
        copy.priorSize() != map_->priorSize())
      return;
    *map_ = std::move(copy);
    changed_ = true;
    updateStats();
    NODELET_INFO("Map rebuilt from %zu corrected keyframes in %.2f s", map_->keyframes().size(),
                 (ros::WallTime::now() - start).toSec());
  }

  // The path of the odometry's frame (the base) through the keyframes, at their corrected poses.
  void publishPath(uint64_t generation, const Isometry& T_camera_child, const ros::Time& stamp)
  {
    const Trajectory poses = mapper_->keyframePoses(T_camera_child);
    std::lock_guard<std::mutex> lock(mutex_);
    if (generation != generation_) return;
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

  // Empties the map, the path and the trajectory (under mutex_ or on the single-threaded queue).
  void clearMap()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++generation_;
    pending_.clear();
    map_->clear();
    odometry_trajectory_.clear();
    path_.poses.clear();
    path_pub_.publish(path_);
    changed_ = true;
    updateStats();
    loops_ = 0;
    revisits_ = 0;
    std::lock_guard<std::mutex> correction_lock(correction_mutex_);
    T_map_odom_ = Isometry::Identity();
  }

  void updateStats()
  {
    points_ = map_->size();
    bytes_ = map_->bytes();
    voxels_ = map_->voxelCount();
    keyframes_ = map_->keyframes().size();
  }

  bool saveMap(SaveMap::Request& request, SaveMap::Response& response)
  {
    MapFileFormat format;
    if (request.format.empty() ? !mapFileFormatFromPath(request.path, &format)
                               : !parseMapFileFormat(request.format, &format))
    {
      response.message = request.format.empty()
                             ? "cannot tell the format of '" + request.path + "': name it .pcd or .ply, or give format"
                             : "format must be pcd or ply, got '" + request.format + "'";
      return true;
    }
    if (!(request.voxel_size >= 0.0) || !std::isfinite(request.voxel_size))
    {
      response.message = "voxel_size must be 0 (the map's) or positive, got " + std::to_string(request.voxel_size);
      return true;
    }
    Cloud::Ptr cloud;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      cloud = map_->toCloud(request.voxel_size);
    }
    const SaveResult result = saveCloudAtomically(*cloud, request.path, format);
    response.success = result.success;
    response.message = result.message;
    response.points = result.success ? result.count : 0;
    if (result.success)
      NODELET_INFO("~save_map: %s", result.message.c_str());
    else
      NODELET_WARN("~save_map failed: %s", result.message.c_str());
    return true;
  }

  bool saveTrajectory(SaveTrajectory::Request& request, SaveTrajectory::Response& response)
  {
    Trajectory odometry;
    uint64_t generation = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      odometry = odometry_trajectory_;
      generation = generation_;
    }
    Trajectory trajectory;
    {
      // A mapper of the map before a reset that no keyframe has cleared yet corrects nothing.
      std::lock_guard<std::mutex> lock(mapper_mutex_);
      trajectory = mapper_generation_ == generation ? mapper_->corrected(odometry) : odometry;
    }
    const SaveResult result = saveTrajectoryAtomically(trajectory, request.path);
    response.success = result.success;
    response.message = result.message;
    response.poses = result.success ? static_cast<uint32_t>(result.count) : 0;
    if (result.success)
      NODELET_INFO("~save_trajectory: %s", result.message.c_str());
    else
      NODELET_WARN("~save_trajectory failed: %s", result.message.c_str());
    return true;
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
      clearMap();
      unmatched_clouds_.clear();
      recent_odoms_.clear();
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
    const bool was = paused_.exchange(true);
    response.success = true;
    response.message = was ? "already paused" : "paused: keyframes are tracked but not inserted";
    NODELET_INFO("~pause: %s", response.message.c_str());
    return true;
  }

  bool resumeService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    const bool was = paused_.exchange(false);
    response.success = true;
    response.message = was ? "resumed: the next keyframe is inserted" : "not paused";
    NODELET_INFO("~resume: %s", response.message.c_str());
    return true;
  }

  void publishDiagnostics(const ros::WallTimerEvent&)
  {
    diagnostic_msgs::DiagnosticStatus status;
    status.name = getName() + ": map";
    status.hardware_id = map_frame_;
    status.level = paused_ ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK;
    status.message = paused_ ? "paused" : "mapping";
    const auto value = [&status](const std::string& key, const std::string& text) {
      diagnostic_msgs::KeyValue pair;
      pair.key = key;
      pair.value = text;
      status.values.push_back(pair);
    };
    value("points", std::to_string(points_.load()));
    value("bytes", std::to_string(bytes_.load()));
    value("voxels", std::to_string(voxels_.load()));
    value("keyframes", std::to_string(keyframes_.load()));
    value("loops_closed", std::to_string(loops_.load()));
    value("revisits", std::to_string(revisits_.load()));
    value("graph_keyframes", std::to_string(graph_keyframes_.load()));
    value("loop_closure_bytes", std::to_string(mapper_bytes_.load()));
    value("keyframes_dropped", std::to_string(keyframes_dropped_.load()));
    value("leaf_size", std::to_string(map_->settings().leaf_size));
    value("paused", paused_ ? "true" : "false");
    value("resident_bytes", std::to_string(residentBytes()));
    auto array = boost::make_shared<diagnostic_msgs::DiagnosticArray>();
    array->header.stamp = ros::Time::now();
    array->status.push_back(status);
    diagnostics_pub_.publish(array);
  }

  std::unique_ptr<VoxelMap> map_;
  std::string map_frame_;
  double publish_rate_ = 1.0;
  // The loop-closure correction: set by the worker, read by the tf and trajectory callbacks.
  std::mutex correction_mutex_;
  Isometry T_map_odom_ = Isometry::Identity();
  // Keyframes and loop closure: changed only by the worker (cleared by it after a reset, see
  // insert()), which reads it without a lock; the others read it under mapper_mutex_.
  std::mutex mapper_mutex_;
  std::unique_ptr<KeyframeMapper> mapper_;
  uint64_t mapper_generation_ = 0;
  std::unique_ptr<StaticTransforms> static_transforms_;

  // Only on the single-threaded queue.
  std::string camera_frame_;  // the keyframes' frame: the trajectory is of it
  ros::Time last_odom_stamp_;
  std::deque<nav_msgs::OdometryConstPtr> recent_odoms_;
  std::deque<RosConstPtr<CloudNormal>> unmatched_clouds_;

  // Under mutex_.
  std::mutex mutex_;
  std::condition_variable work_;
  std::deque<PendingKeyframe> pending_;
  uint64_t generation_ = 0;  // counts clears: a keyframe queued before one is dropped
  bool publish_requested_ = false, changed_ = false, stopping_ = false;
  // The camera's odometry poses (T_odom_camera): ~save_trajectory corrects them by the keyframes.
  Trajectory odometry_trajectory_;
  nav_msgs::Path path_;

  std::atomic<bool> paused_{false};
  std::atomic<size_t> points_{0}, bytes_{0}, voxels_{0}, keyframes_{0}, loops_{0};
  // Keyframes that were revisits (not in the map), in the pose graph, and dropped from pending_;
  // loop closure's memory.
  std::atomic<size_t> revisits_{0}, graph_keyframes_{0}, keyframes_dropped_{0}, mapper_bytes_{0};

  std::thread worker_;
  ros::CallbackQueue service_queue_;
  std::unique_ptr<ros::AsyncSpinner> service_spinner_;
  ros::Publisher map_pub_, path_pub_, diagnostics_pub_;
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
  std::array<size_t, 3> autosaved_state_{};  // generation, keyframes, points of the last autosave
  std::atomic<bool> prior_loaded_{true};
  // Last, so that it is destroyed first: its destructor waits for the loading thread, which uses
  // the members above.
  std::future<void> loading_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::MapAccumulatorNodelet, nodelet::Nodelet)
