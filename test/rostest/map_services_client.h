#pragma once
// What the rostests of the map accumulator's services share: a temporary folder, the map's figures
// from /diagnostics and ~save_map calls (waiting is ros_test_support.h's).
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <kinect_mapping/SaveMap.h>

#include "ros_test_support.h"

namespace kinect_mapping
{
namespace test
{
/// A new folder /tmp/NAME.XXXXXX; empty when it cannot be made.
inline std::filesystem::path makeTempDir(const std::string& name)
{
  std::string pattern = "/tmp/" + name + ".XXXXXX";
  if (!::mkdtemp(pattern.data())) return {};
  return pattern;
}

/// What the map accumulator's "map" status on /diagnostics says.
struct MapFigures
{
  size_t points = 0;
  size_t keyframes = 0;
  size_t bytes = 0;
};

/// The figures of the map accumulator's "map" status on /diagnostics, as last reported.
class MapDiagnostics
{
public:
  /// Listens for the status "NODE: map" (NODE as "/mapping/map_accumulator").
  explicit MapDiagnostics(const std::string& node) : status_name_(node + ": map")
  {
    subscriber_ = nh_.subscribe("/diagnostics", 10, &MapDiagnostics::callback, this);
  }
  MapDiagnostics(const MapDiagnostics&) = delete;
  MapDiagnostics& operator=(const MapDiagnostics&) = delete;

  /// All figures of one message.
  MapFigures latest()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return figures_;
  }
  size_t points() { return latest().points; }
  size_t keyframes() { return latest().keyframes; }
  /// Messages with the status received since the start or clear().
  int count()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  /// Forgets what came so far (a restarted node reports from zero).
  void clear()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    count_ = 0;
    figures_ = MapFigures();
  }
  /// Waits for two more messages, so that the figures are newer than anything before the call.
  bool waitForFresh(double seconds)
  {
    const int seen = count();
    return waitFor([&] { return count() >= seen + 2; }, seconds);
  }

private:
  void callback(const diagnostic_msgs::DiagnosticArrayConstPtr& array)
  {
    for (const diagnostic_msgs::DiagnosticStatus& status : array->status)
    {
      if (status.name != status_name_) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      ++count_;
      for (const diagnostic_msgs::KeyValue& value : status.values)
      {
        if (value.key == "points") figures_.points = std::stoull(value.value);
        if (value.key == "bytes") figures_.bytes = std::stoull(value.value);
        if (value.key == "keyframes") figures_.keyframes = std::stoull(value.value);
      }
    }
  }

  const std::string status_name_;
  ros::NodeHandle nh_;
  ros::Subscriber subscriber_;
  std::mutex mutex_;
  int count_ = 0;
  MapFigures figures_;
};

/// Calls NODE/save_map, first waiting up to `wait_seconds` for the service when that is positive;
/// a call that does not go through is a test failure (the response then says success false).
inline SaveMap::Response saveMap(const std::string& node, const std::string& path, const std::string& format = "",
                                 double voxel_size = 0.0, double wait_seconds = 0.0)
{
  SaveMap call;
  call.request.path = path;
  call.request.format = format;
  call.request.voxel_size = voxel_size;
  const std::string service = node + "/save_map";
  if (wait_seconds > 0.0)
  {
    EXPECT_TRUE(ros::service::waitForService(service, static_cast<int>(wait_seconds * 1000.0))) << service;
  }
  EXPECT_TRUE(ros::service::call(service, call)) << service;
  return call.response;
}
}  // namespace test
}  // namespace kinect_mapping
