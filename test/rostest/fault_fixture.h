#pragma once
// What the fault-injection rostests share: the chain of pipeline.launch.xml fed with rendered
// frames, and what comes out of it: odometry by stamp, registration status, the map's size from
// /diagnostics, map_cloud messages, warnings on /rosout, and the manager's list of nodelets.
#include <algorithm>
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <kinect_mapping/RegistrationStatus.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/NodeletList.h>
#include <rosgraph_msgs/Log.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <kinect_mapping/simulated_scene.h>

#include "sim_messages.h"

namespace kinect_mapping
{
namespace test
{
const std::string kCameraFrame = "camera_depth_optical_frame";

inline double angleDeg(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }

/// The map's size as the map accumulator last reported it on /diagnostics.
struct MapSize
{
  long points = -1;
  long keyframes = -1;
  int map_clouds = 0;  // map_cloud messages received so far
};

class FaultTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    depth_pub_ = nh_.advertise<sensor_msgs::Image>("camera/depth/image_raw", 50);
    info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("camera/depth/camera_info", 50);
    odom_sub_ = nh_.subscribe("odom", 200, &FaultTest::odomCallback, this);
    status_sub_ = nh_.subscribe("registration_status", 200, &FaultTest::statusCallback, this);
    map_sub_ = nh_.subscribe("map_cloud", 2, &FaultTest::mapCallback, this);
    diagnostics_sub_ = nh_.subscribe("/diagnostics", 10, &FaultTest::diagnosticsCallback, this);
    rosout_sub_ = nh_.subscribe("/rosout", 1000, &FaultTest::rosoutCallback, this);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30);
    while (depth_pub_.getNumSubscribers() == 0 && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    ASSERT_GT(depth_pub_.getNumSubscribers(), 0u) << "depth_to_cloud never subscribed";
    std::string error;
    ASSERT_TRUE(tf_buffer_.canTransform("base_link", kCameraFrame, ros::Time(0), ros::Duration(10.0), &error)) << error;
    T_base_camera_ = tf2::transformToEigen(tf_buffer_.lookupTransform("base_link", kCameraFrame, ros::Time(0)));
    // Each test starts with an empty map and the odometry at the identity.
    ros::ServiceClient reset = nh_.serviceClient<std_srvs::Trigger>("map_accumulator/reset");
    ASSERT_TRUE(reset.waitForExistence(ros::Duration(10.0)));
    std_srvs::Trigger trigger;
    ASSERT_TRUE(reset.call(trigger) && trigger.response.success) << trigger.response.message;
    std::lock_guard<std::mutex> lock(mutex_);
    keyframes_since_reset_ = 0;
  }

  // The subscriptions end before the members their callbacks fill do (the spinner's threads run on).
  void TearDown() override
  {
    expectAllNodeletsAlive();
    for (ros::Subscriber* sub : {&odom_sub_, &status_sub_, &map_sub_, &diagnostics_sub_, &rosout_sub_}) sub->shutdown();
  }

  void odomCallback(const nav_msgs::OdometryConstPtr& odom)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    odoms_[odom->header.stamp].push_back(odom);
    changed_.notify_all();
  }
  void statusCallback(const kinect_mapping::RegistrationStatusConstPtr& status)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    statuses_[status->header.stamp] = status;
    if (status->converged && status->keyframe) ++keyframes_since_reset_;
    changed_.notify_all();
  }
  void mapCallback(const sensor_msgs::PointCloud2ConstPtr&)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++map_.map_clouds;
    changed_.notify_all();
  }
  void diagnosticsCallback(const diagnostic_msgs::DiagnosticArrayConstPtr& array)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& status : array->status)
    {
      if (status.name.find("map_accumulator") == std::string::npos) continue;
      for (const auto& pair : status.values)
      {
        if (pair.key == "points") map_.points = std::stol(pair.value);
        if (pair.key == "keyframes") map_.keyframes = std::stol(pair.value);
      }
      ++diagnostics_received_;
    }
    changed_.notify_all();
  }
  void rosoutCallback(const rosgraph_msgs::LogConstPtr& log)
  {
    if (log->level < rosgraph_msgs::Log::WARN) return;
    std::lock_guard<std::mutex> lock(mutex_);
    warnings_.push_back(log->msg);
    changed_.notify_all();
  }

  /// Publishes camera_info, then the image (depth_to_cloud pairs an image with the last camera_info).
  void publish(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr& info)
  {
    info_pub_.publish(info);
    ros::WallDuration(0.005).sleep();
    depth_pub_.publish(depth);
  }

  /// Publishes the rendered frame at `T_world_camera`.
  void publishFrame(const Isometry& T_world_camera, const ros::Time& stamp)
  {
    const RenderedFrame frame = renderFrame(scene_, T_world_camera, camera_, frame_index_++);
    publish(depthMessage(frame, stamp, kCameraFrame), cameraInfo(camera_.intrinsics, stamp, kCameraFrame));
  }

  // Odometry messages at `stamp` (within the microsecond PCL headers keep); under mutex_.
  std::vector<nav_msgs::OdometryConstPtr> odomsAt(const ros::Time& stamp)
  {
    std::vector<nav_msgs::OdometryConstPtr> found;
    // Stamp 0 is a fault under test: no time before it.
    const ros::Time from = stamp.toNSec() > 1000 ? stamp - ros::Duration(1e-6) : ros::Time();
    for (auto it = odoms_.lower_bound(from);
         it != odoms_.end() && it->first <= stamp + ros::Duration(1e-6); ++it)
      found.insert(found.end(), it->second.begin(), it->second.end());
    return found;
  }

  size_t odomCount(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return odomsAt(stamp).size();
  }

  /// The `n`-th odometry message at `stamp`, waiting up to `seconds` for it.
  nav_msgs::OdometryConstPtr waitForOdometry(const ros::Time& stamp, double seconds = 10.0, size_t n = 1)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return odomsAt(stamp).size() >= n; });
    const auto found = odomsAt(stamp);
    return found.size() >= n ? found[n - 1] : nullptr;
  }

  kinect_mapping::RegistrationStatusConstPtr statusAt(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = statuses_.lower_bound(stamp.toNSec() > 1000 ? stamp - ros::Duration(1e-6) : ros::Time());
    return it != statuses_.end() && it->first <= stamp + ros::Duration(1e-6) ? it->second : nullptr;
  }

  static bool tracked(const nav_msgs::Odometry& odom) { return odom.pose.covariance[0] < 1.0; }

  /// The camera's pose in the odom frame, from the odometry of the base.
  Isometry cameraPose(const nav_msgs::Odometry& odom) const
  {
    Isometry T_odom_base;
    tf2::fromMsg(odom.pose.pose, T_odom_base);
    return T_odom_base * T_base_camera_;
  }

  /// Index into the warnings: those after it are new.
  size_t warningMark()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return warnings_.size();
  }

  /// A warning after `mark` containing `text`, waiting up to `seconds` (rosout is asynchronous).
  bool waitForWarning(const std::string& text, size_t mark, double seconds = 3.0)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return countWarnings(text, mark) > 0; });
  }

  // Under mutex_.
  size_t countWarnings(const std::string& text, size_t mark) const
  {
    return std::count_if(warnings_.begin() + std::min(mark, warnings_.size()), warnings_.end(),
                         [&](const std::string& w) { return w.find(text) != std::string::npos; });
  }

  std::string warningsSince(size_t mark)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string all;
    for (size_t i = mark; i < warnings_.size(); ++i) all += "\n  " + warnings_[i];
    return all;
  }

  /// The map once it holds every keyframe the registration announced since the reset, as the
  /// next /diagnostics message (1 Hz) reports it.
  MapSize settledMap()
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::seconds(5), [&] { return map_.keyframes >= keyframes_since_reset_; });
    const int received = diagnostics_received_;
    changed_.wait_for(lock, std::chrono::seconds(3), [&] { return diagnostics_received_ > received; });
    return map_;
  }

  void expectAllNodeletsAlive()
  {
    nodelet::NodeletList list;
    ASSERT_TRUE(ros::service::call("manager/list", list)) << "the nodelet manager does not answer";
    for (const std::string name : {"depth_to_cloud", "downsample", "features", "registration", "map_accumulator"})
      EXPECT_NE(std::find(list.response.nodelets.begin(), list.response.nodelets.end(), ros::names::resolve(name)),
                list.response.nodelets.end())
          << name << " is not loaded any more";
  }

  ros::NodeHandle nh_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_{tf_buffer_};
  Isometry T_base_camera_ = Isometry::Identity();
  ros::Publisher depth_pub_, info_pub_;
  ros::Subscriber odom_sub_, status_sub_, map_sub_, diagnostics_sub_, rosout_sub_;

  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<ros::Time, std::vector<nav_msgs::OdometryConstPtr>> odoms_;
  std::map<ros::Time, kinect_mapping::RegistrationStatusConstPtr> statuses_;
  long keyframes_since_reset_ = 0;
  MapSize map_;
  int diagnostics_received_ = 0;
  std::vector<std::string> warnings_;

  SimulatedScene scene_ = makeIndoorRoom(1);
  SimulatedCameraSettings camera_;
  unsigned frame_index_ = 0;
};
}  // namespace test
}  // namespace kinect_mapping
