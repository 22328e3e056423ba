// replay.launch on make_fault_bag's faults of a real recording (test_fault_replay.test): frames
// without depth, a blank wall, two swapped stamps and dropped frames must cost the chain only those
// frames. The odometry never restarts, ~save_trajectory is one sequence of the path without jumps,
// and the map holds as many points as map_bag's map of the same path without the faults (within
// 10 %).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <regex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <kinect_mapping/SaveTrajectory.h>
#include <kinect_mapping/trajectory.h>

#include "paused_replay.h"
#include "ros_test_support.h"
#include "tum_datasets.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
constexpr double kSeconds = 12.0;
// make_fault_bag stamps path time t at 1000 s + t, every 1/15 s.
constexpr double kLastStamp = 1000.0 + kSeconds - 1.0 / 15.0;
const char* const kFaults = " --blackout 30:10 --wall 60:5 --swap-stamps 6.0 --drop 100:3";
const std::string kMapStatus = "/mapping/map_accumulator: map";

std::string cleanBag(const std::string& bag) { return bag + ".clean.bag"; }

// Writes the fault bag and the same path without faults (one frame dropped at the end: the flags
// ask for a fault), prints the fault bag's path for the .test file's param; the exit status.
int prepareBags(const std::string& bag)
{
  const fs::path log = bag + ".log";
  const std::string seconds = " --seconds " + std::to_string(kSeconds);
  int status = runCommand(toolPath("make_fault_bag") + " --output " + bag + seconds + kFaults, log);
  if (status == 0)
    status = runCommand(toolPath("make_fault_bag") + " --output " + cleanBag(bag) + seconds + " --drop 179:1", log);
  if (status != 0) std::fprintf(stderr, "test_fault_replay: make_fault_bag failed:\n%s", readText(log).c_str());
  fs::remove(log);
  if (status == 0) std::printf("%s", bag.c_str());
  return status;
}

double numberIn(const std::string& json, const std::string& key)
{
  std::smatch match;
  if (!std::regex_search(json, match, std::regex("\"" + key + "\": ([-0-9.e+]+)"))) return -1.0;
  return std::stod(match[1]);
}
}  // namespace

TEST(FaultReplay, TheFaultsCostOnlyTheirFramesOneMapOneTrajectory)
{
  ros::NodeHandle nh;
  std::string bag;
  ASSERT_TRUE(nh.getParam("/test_fault_replay_bag", bag)) << "test_fault_replay.test sets /test_fault_replay_bag";
  ASSERT_TRUE(fs::exists(bag)) << bag;

  std::mutex mutex;
  double last_stamp = 0.0;
  size_t points = 0, keyframes_dropped = 0;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>("/mapping/odom", 300, [&](const nav_msgs::OdometryConstPtr& odom) {
    std::lock_guard<std::mutex> lock(mutex);
    last_stamp = std::max(last_stamp, odom->header.stamp.toSec());
  });
  std::string odometry_restarts;
  ros::Subscriber diagnostics_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArrayConstPtr& array) {
        std::lock_guard<std::mutex> lock(mutex);
        for (const diagnostic_msgs::DiagnosticStatus& status : array->status)
          for (const diagnostic_msgs::KeyValue& value : status.values)
          {
            if (status.name == kMapStatus && value.key == "points") points = std::stoull(value.value);
            if (status.name == kMapStatus && value.key == "keyframes_dropped")
              keyframes_dropped = std::stoull(value.value);
            if (status.name == "/mapping/odometry: tracking" && value.key == "time_restarts")
              odometry_restarts = value.value;
          }
      });
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  Isometry T_base_camera;
  ASSERT_TRUE(resumePausedReplay(buffer, "camera_depth_optical_frame", &T_base_camera));
  EXPECT_TRUE(waitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return last_stamp >= kLastStamp - 0.2;
      },
      2 * kSeconds + 30))
      << "the odometry reached only " << last_stamp;
  // The map accumulator's worker takes the last keyframes; its status comes once a second.
  ros::WallDuration(3.0).sleep();

  const fs::path dir = fs::path(bag).replace_extension("out");
  fs::create_directories(dir);
  struct RemoveDir
  {
    fs::path path;
    ~RemoveDir() { fs::remove_all(path); }
  } remove_dir{dir};
  SaveTrajectory save;
  save.request.path = (dir / "trajectory.txt").string();
  ASSERT_TRUE(ros::service::call("/mapping/map_accumulator/save_trajectory", save));
  ASSERT_TRUE(save.response.success) << save.response.message;
  const Trajectory trajectory = readTumTrajectory(save.request.path);
  EXPECT_FALSE(fs::exists(dir / "trajectory_segments")) << "a part of the path is in a segment of its own: "
                                                        << save.response.message;

  // Without faults the path has 180 frames; 10 have no depth, 5 are wall, 1 comes late, 3 are dropped.
  EXPECT_GE(trajectory.size(), 150u);
  double top_speed = 0.0;
  for (size_t k = 1; k < trajectory.size(); ++k)
  {
    const double dt = trajectory[k].timestamp - trajectory[k - 1].timestamp;
    ASSERT_GT(dt, 0.0) << k;
    const double step = (trajectory[k].pose.translation() - trajectory[k - 1].pose.translation()).norm();
    top_speed = std::max(top_speed, step / dt);
  }
  // The path moves the camera at 0.3 m/s at most, across the gaps too (the swapped pair doubles
  // it: frame 90 holds 91's stamp); a restart at the identity would jump a metre in 1/15 s.
  EXPECT_LT(top_speed, 1.0) << "the trajectory jumps";

  const fs::path log = dir / "map_bag.log";
  ASSERT_EQ(runCommand(toolPath("map_bag") + " --bag " + cleanBag(bag) + " --output " + (dir / "clean").string(), log), 0)
      << readText(log);
  const double clean_points = numberIn(readText(dir / "clean" / "summary.json"), "map_points");
  std::lock_guard<std::mutex> lock(mutex);
  std::printf("fault_replay: %zu poses saved, top speed %.3f m/s; map %zu points live on the faults, %.0f by map_bag "
              "without them; odometry time restarts %s\n",
              trajectory.size(), top_speed, points, clean_points, odometry_restarts.c_str());
  std::fflush(stdout);
  EXPECT_EQ(odometry_restarts, "0");
  ASSERT_GT(clean_points, 0.0);
  if (keyframes_dropped == 0)
  {
    EXPECT_NEAR(static_cast<double>(points), clean_points, 0.10 * clean_points);
  }
  else
  {
    // On a loaded machine the map accumulator drops the oldest waiting keyframe rather than fall
    // behind (map_accumulator.h): its part of the map is missing, nothing is added.
    std::printf("fault_replay: %zu keyframes dropped by the map accumulator\n", keyframes_dropped);
    EXPECT_LT(static_cast<double>(points), 1.10 * clean_points);
    EXPECT_GT(static_cast<double>(points), 0.5 * clean_points);
  }
}

int main(int argc, char** argv)
{
  if (argc == 3 && std::string(argv[1]) == "--prepare-bags") return prepareBags(argv[2]);
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_fault_replay");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int status = RUN_ALL_TESTS();
  std::string bag;
  if (ros::param::get("/test_fault_replay_bag", bag))
  {
    fs::remove(bag);
    fs::remove(cleanBag(bag));
  }
  return status;
}
