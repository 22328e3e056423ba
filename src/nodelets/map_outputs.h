#pragma once
// What the map accumulator nodelet reports of its MapAccumulator: the merged cloud (latched, only
// while subscribed), the keyframe path (latched), tf map -> odom, the map's size for
// /diagnostics, and the log of its loop closures, relocalizations, rebuilds and dropped keyframes.
#include <cmath>
#include <string>
#include <utility>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/map_accumulator.h>
#include <kinect_mapping/resident_memory.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
class MapOutputs
{
public:
  /// Advertises map_cloud and path through `nh`; logs as the nodelet `name`.
  MapOutputs(ros::NodeHandle& nh, std::string map_frame, std::string name)
    : map_frame_(std::move(map_frame)), name_(std::move(name))
  {
    path_.header.frame_id = map_frame_;
    map_pub_ = nh.advertise<Cloud>("map_cloud", 1, true);
    path_pub_ = nh.advertise<nav_msgs::Path>("path", 1, true);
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

  /// The path of the odometry's frame (the base) through the keyframes, at their corrected poses;
  /// under the accumulator's lock (see AccumulatorKeyframe::inserted and accumulatorCallbacks).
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

  /// map -> odom, stamped like the odometry message `odom` so that map -> camera can be looked up
  /// at every frame's time.
  void publishMapToOdom(const Isometry& T_map_odom, const nav_msgs::Odometry& odom)
  {
    geometry_msgs::TransformStamped transform = tf2::eigenToTransform(T_map_odom);
    transform.header.stamp = odom.header.stamp;
    transform.header.frame_id = map_frame_;
    transform.child_frame_id = odom.header.frame_id;
    tf_broadcaster_.sendTransform(transform);
  }

  /// Logs what became of the keyframe at `stamp` handed to `accumulator`.
  void reportAdmission(const MapAccumulator& accumulator, const AccumulatorAdmission& admission, double stamp) const
  {
    if (!admission.queued) NODELET_DEBUG("Paused: keyframe at %.3f s not inserted", stamp);
    if (admission.dropped)
      NODELET_WARN_THROTTLE(10, "Map accumulator's pending keyframe queue is full (%zu keyframes wait for loop closure "
                            "and the map): dropped the oldest, at %.3f s (%zu dropped so far)",
                            accumulator.settings().max_pending_keyframes, admission.dropped_stamp,
                            admission.dropped_total);
  }

  /// The map's state and size, after what the status says of the input: WARN while paused or
  /// relocalizing (keyframes do not reach the map).
  static void reportMap(const MapAccumulator& accumulator, DiagnosticStatus& status)
  {
    const MapAccumulatorStats stats = accumulator.stats();
    const bool paused = accumulator.paused();
    if (paused)
      status.mergeSummary(DiagnosticStatus::WARN, "paused");
    else if (stats.relocalizing)
      status.mergeSummary(DiagnosticStatus::WARN, "relocalizing: keyframes join only the pose graph until one "
                                                  "closes a loop");
    else if (status.level == DiagnosticStatus::OK)
      status.message = "mapping; " + status.message;
    const auto value = [&status](const std::string& key, const std::string& text) { status.add(key, text); };
    using Count = std::pair<const char*, size_t>;
    for (const auto& [key, count] :
         {Count{"points", stats.points}, Count{"bytes", stats.bytes}, Count{"voxels", stats.voxels},
          Count{"keyframes", stats.keyframes}, Count{"loops_closed", stats.loops_closed},
          Count{"revisits", stats.revisits}, Count{"graph_keyframes", stats.graph_keyframes},
          Count{"graph_nodes", stats.graph_nodes}, Count{"graph_edges", stats.graph_edges},
          Count{"loop_closure_bytes", stats.loop_closure_bytes}, Count{"keyframes_dropped", stats.keyframes_dropped}})
      value(key, std::to_string(count));
    value("voxel_size", std::to_string(accumulator.settings().map.voxel_size));
    value("paused", paused ? "true" : "false");
    value("relocalizing", stats.relocalizing ? "true" : "false");
    value("resident_bytes", std::to_string(residentBytes()));
  }

private:
  // For the NODELET_* macros: logs under the nodelet's name.
  const std::string& getName() const { return name_; }

  const std::string map_frame_;
  const std::string name_;
  ros::Publisher map_pub_, path_pub_;
  nav_msgs::Path path_;  // see accumulatorCallbacks()
  tf2_ros::TransformBroadcaster tf_broadcaster_;
};
}  // namespace kinect_mapping
