#pragma once
// What the fault-injection rostests share: the chain of pipeline.launch.xml fed with rendered
// frames, and what comes out of it: odometry by stamp, registration status, the map's size from
// /diagnostics, map_cloud messages, warnings on /rosout, and the manager's list of nodelets.
// Every wait is on a condition with a generous wall-clock bound (kWait): `make test` runs two
// rostests at once on a machine others load too, so nothing may depend on how fast the chain is.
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

#include <kinect_mapping/sim/simulated_scene.h>

#include "sim_messages.h"

namespace kinect_mapping
{
namespace test
{
const std::string kCameraFrame = "camera_depth_optical_frame";
/// Seconds any one wait may take before the test gives up: far more than a loaded machine needs.
constexpr double kWait = 30.0;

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
    // Every connection up before the first frame: a message sent before its subscriber is
    // connected is lost (the first camera_info, the first odometry).
    ASSERT_TRUE(waitUntil([&] {
      return depth_pub_.getNumSubscribers() > 0 && info_pub_.getNumSubscribers() > 0 &&
             odom_sub_.getNumPublishers() > 0 && status_sub_.getNumPublishers() > 0 &&
             diagnostics_sub_.getNumPublishers() > 0;
    }, 2 * kWait)) << "the chain is not connected: depth " << depth_pub_.getNumSubscribers() << ", camera_info "
                   << info_pub_.getNumSubscribers() << ", odom " << odom_sub_.getNumPublishers() << ", status "
                   << status_sub_.getNumPublishers() << ", diagnostics " << diagnostics_sub_.getNumPublishers();
    std::string error;
    ASSERT_TRUE(tf_buffer_.canTransform("base_link", kCameraFrame, ros::Time(0), ros::Duration(kWait), &error)) << error;
    T_base_camera_ = tf2::transformToEigen(tf_buffer_.lookupTransform("base_link", kCameraFrame, ros::Time(0)));
    // The manager's warnings reach this test's /rosout subscription.
    ASSERT_TRUE(flushWarnings()) << "no warning of depth_to_cloud reached /rosout";
    // Each test starts with an empty map and the odometry at the identity.
    ros::ServiceClient reset = nh_.serviceClient<std_srvs::Trigger>("map_accumulator/reset");
    ASSERT_TRUE(reset.waitForExistence(ros::Duration(kWait)));
    std_srvs::Trigger trigger;
    ASSERT_TRUE(reset.call(trigger) && trigger.response.success) << trigger.response.message;
    std::lock_guard<std::mutex> lock(mutex_);
    keyframes_since_reset_ = 0;
  }

  /// Polls `condition` until it holds or `seconds` have passed (for what no callback reports:
  /// connections).
  template <class Condition>
  static bool waitUntil(const Condition& condition, double seconds = kWait)
  {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
    while (!condition())
    {
      if (ros::WallTime::now() > deadline) return false;
      ros::WallDuration(0.02).sleep();
    }
    return true;
  }

  /// Sends depth_to_cloud an image of an encoding of its own (a warning never throttled) and
  /// waits for that warning: the images before it have been through depth_to_cloud (its queue is
  /// first in, first out) and their warnings, logged before it by the same process, are here.
  /// Sent again every 2 s while none has come: this test's /rosout subscription is new in each
  /// test, and what goes out before it is connected is lost.
  bool flushWarnings(double seconds = 2 * kWait)
  {
    // Numbered for the process, not the test: each encoding is warned about once.
    static uint32_t flushes = 0;
    const size_t mark = warningMark();
    std::vector<std::string> sent;
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
    while (ros::WallTime::now() < deadline)
    {
      const uint32_t flush = ++flushes;
      sent.push_back("Unsupported depth encoding 'flush_" + std::to_string(flush) + "'");
      auto info = cameraInfo(camera_.intrinsics, ros::Time(1, flush), kCameraFrame);
      auto image = boost::make_shared<sensor_msgs::Image>();
      image->header = info->header;
      image->width = info->width;
      image->height = info->height;
      image->encoding = "flush_" + std::to_string(flush);
      image->step = 2 * image->width;
      image->data.resize(static_cast<size_t>(image->step) * image->height);
      publish(image, info);
      std::unique_lock<std::mutex> lock(mutex_);
      if (changed_.wait_for(lock, std::chrono::seconds(2), [&] {
            return std::any_of(sent.begin(), sent.end(), [&](const std::string& w) { return countWarnings(w, mark) > 0; });
          }))
        return true;
    }
    return false;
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

  /// Publishes camera_info, then the image (depth_to_cloud pairs them by stamp, whichever comes first).
  void publish(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr& info)
  {
    info_pub_.publish(info);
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
  nav_msgs::OdometryConstPtr waitForOdometry(const ros::Time& stamp, double seconds = kWait, size_t n = 1)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return odomsAt(stamp).size() >= n; });
    const auto found = odomsAt(stamp);
    return found.size() >= n ? found[n - 1] : nullptr;
  }

  kinect_mapping::RegistrationStatusConstPtr statusAt(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return statusAtLocked(stamp);
  }

  /// The registration status at `stamp`, waiting up to `seconds` for it (it comes on a connection
  /// of its own: after the odometry of its frame, at times).
  kinect_mapping::RegistrationStatusConstPtr waitForStatus(const ros::Time& stamp, double seconds = kWait)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return statusAtLocked(stamp) != nullptr; });
    return statusAtLocked(stamp);
  }

  // Under mutex_.
  kinect_mapping::RegistrationStatusConstPtr statusAtLocked(const ros::Time& stamp) const
  {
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
  bool waitForWarning(const std::string& text, size_t mark, double seconds = kWait)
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

  /// The map once it holds every keyframe the odometry announced since the reset, as the
  /// next /diagnostics message (1 Hz) after that reports it (points and keyframes are counted
  /// apart: one message may have caught the one before the other). `settled` says whether it did
  /// within the bound.
  MapSize settledMap(bool* settled = nullptr)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    bool ok = changed_.wait_for(lock, std::chrono::duration<double>(kWait),
                                [&] { return map_.keyframes >= keyframes_since_reset_; });
    const int received = diagnostics_received_;
    ok = changed_.wait_for(lock, std::chrono::duration<double>(kWait),
                           [&] { return diagnostics_received_ > received; }) && ok;
    if (settled) *settled = ok;
    return map_;
  }

  void expectAllNodeletsAlive()
  {
    nodelet::NodeletList list;
    ASSERT_TRUE(ros::service::call("manager/list", list)) << "the nodelet manager does not answer";
    for (const std::string name : {"depth_to_cloud", "downsample", "features", "odometry", "map_accumulator"})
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
  // The basic sensor model: these tests exercise the chain's handling of its input, not the sensor.
  SimulatedCameraSettings camera_ = [] {
    SimulatedCameraSettings camera;
    camera.noise_model = NoiseModel::basic;
    return camera;
  }();
  unsigned frame_index_ = 0;
};
}  // namespace test
}  // namespace kinect_mapping
