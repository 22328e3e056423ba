// The map accumulator's services while simulation.launch maps: ~save_map writes PCD and PLY
// files with the map's points, ~save_trajectory a TUM file; ~pause stops the map's growth but not
// the odometry; ~reset empties the map and restarts the odometry; ~resume grows the map again; a
// save that cannot be written fails with the reason and leaves the old file; a relative path is
// the manager's working directory's, and the reply names the absolute path written. /diagnostics
// reports the map's points and bytes throughout.
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <kinect_mapping/SaveMap.h>
#include <kinect_mapping/SaveTrajectory.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/types.h>

#include "map_services_client.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using test::waitFor;

namespace
{
const std::string kNode = "/mapping/map_accumulator";
const std::string kServices = kNode + "/";

std::string readFile(const fs::path& path)
{
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

class MapServicesTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    dir_ = test::makeTempDir("test_map_services");
    ASSERT_FALSE(dir_.empty());
    odom_sub_ = nh_.subscribe<nav_msgs::Odometry>("/mapping/odom", 100, [this](const nav_msgs::OdometryConstPtr& odom) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++odoms_;
      tracked_ += odom->pose.covariance[0] < 1.0;
      min_translation_ = std::min(min_translation_, Eigen::Vector3d(odom->pose.pose.position.x, odom->pose.pose.position.y,
                                                                    odom->pose.pose.position.z)
                                                        .norm());
    });
    for (const char* name : {"save_map", "save_trajectory", "reset", "pause", "resume"})
      ASSERT_TRUE(ros::service::waitForService(kServices + name, 30000)) << kServices << name;
  }

  void TearDown() override
  {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  // Figures newer than what came before the call.
  void freshDiagnostics() { EXPECT_TRUE(diagnostics_.waitForFresh(5)) << "no diagnostics"; }

  size_t points() { return diagnostics_.points(); }
  size_t keyframes() { return diagnostics_.keyframes(); }
  int trackedOdometry()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return tracked_;
  }

  static std_srvs::Trigger::Response trigger(const std::string& name)
  {
    std_srvs::Trigger call;
    EXPECT_TRUE(ros::service::call(kServices + name, call)) << name;
    EXPECT_TRUE(call.response.success) << name << ": " << call.response.message;
    return call.response;
  }

  static SaveMap::Response saveMap(const std::string& path, const std::string& format = "", double voxel_size = 0.0)
  {
    return test::saveMap(kNode, path, format, voxel_size);
  }

  ros::NodeHandle nh_;
  fs::path dir_;
  test::MapDiagnostics diagnostics_{kNode};
  ros::Subscriber odom_sub_;
  std::mutex mutex_;  // the odometry's figures below
  int odoms_ = 0, tracked_ = 0;
  double min_translation_ = 1e9;
};
}  // namespace

TEST_F(MapServicesTest, SaveMapPauseResetResume)
{
  ASSERT_TRUE(waitFor([&] { return points() > 10000 && keyframes() >= 2 && trackedOdometry() >= 10; }, 40))
      << "the map did not grow: " << points() << " points, " << keyframes() << " keyframes, " << trackedOdometry()
      << " tracked frames";
  const test::MapFigures figures = diagnostics_.latest();
  EXPECT_GT(figures.bytes, figures.points * 16) << "bytes count the voxels and the kept keyframes";

  // Saving while the map grows: each file holds what the response says.
  const SaveMap::Response pcd = saveMap((dir_ / "map.pcd").string());
  ASSERT_TRUE(pcd.success) << pcd.message;
  EXPECT_GT(pcd.points, 10000u);
  Cloud loaded;
  ASSERT_EQ(pcl::io::loadPCDFile((dir_ / "map.pcd").string(), loaded), 0);
  EXPECT_EQ(loaded.size(), pcd.points);
  EXPECT_FALSE(fs::exists(dir_ / "map.pcd.tmp"));

  const SaveMap::Response ply = saveMap((dir_ / "map_ply").string(), "ply", 0.05);
  ASSERT_TRUE(ply.success) << ply.message;
  Cloud loaded_ply;
  ASSERT_EQ(pcl::io::loadPLYFile((dir_ / "map_ply").string(), loaded_ply), 0);
  EXPECT_EQ(loaded_ply.size(), ply.points);
  EXPECT_GT(ply.points, 0u);
  EXPECT_LT(ply.points, pcd.points / 5) << "5 cm cubes hold many 1 cm voxels";

  SaveTrajectory trajectory;
  trajectory.request.path = (dir_ / "trajectory.txt").string();
  ASSERT_TRUE(ros::service::call(kServices + "save_trajectory", trajectory));
  ASSERT_TRUE(trajectory.response.success) << trajectory.response.message;
  // Every tracked frame since the start in which the camera moved (the simulated one always does).
  EXPECT_GE(trajectory.response.poses, 10u) << trackedOdometry() << " tracked frames seen by this test";
  EXPECT_EQ(readTumTrajectory(trajectory.request.path).size(), trajectory.response.poses);

  // Paused: the odometry goes on, the map stands still.
  trigger("pause");
  ros::WallDuration(0.5).sleep();  // a keyframe already queued may still go in
  freshDiagnostics();
  const size_t paused_points = points(), paused_keyframes = keyframes();
  const int tracked_before = trackedOdometry();
  ros::WallDuration(4.0).sleep();
  freshDiagnostics();
  EXPECT_GT(trackedOdometry(), tracked_before + 5) << "pausing the map must not stop the odometry";
  EXPECT_EQ(points(), paused_points);
  EXPECT_EQ(keyframes(), paused_keyframes);

  // Reset (still paused): an empty map, and the odometry starts again at the identity.
  {
    std::lock_guard<std::mutex> lock(mutex_);
    min_translation_ = 1e9;
  }
  const std_srvs::Trigger::Response reset = trigger("reset");
  EXPECT_NE(reset.message.find("odometry reset"), std::string::npos) << reset.message;
  freshDiagnostics();
  EXPECT_EQ(points(), 0u);
  EXPECT_EQ(keyframes(), 0u);
  const SaveMap::Response empty = saveMap((dir_ / "empty.pcd").string());
  ASSERT_TRUE(empty.success) << empty.message;
  EXPECT_EQ(empty.points, 0u);
  EXPECT_TRUE(waitFor([&] { std::lock_guard<std::mutex> lock(mutex_); return min_translation_ < 1e-6; }, 10))
      << "no odometry at the identity after the reset";

  // Resumed: the map grows again.
  trigger("resume");
  EXPECT_TRUE(waitFor([&] { return points() > 10000; }, 20)) << points() << " points after resuming";
}

// The caller does not know the manager's working directory: the reply says where the file is.
TEST_F(MapServicesTest, ARelativePathIsAnsweredWithTheAbsolutePathWritten)
{
  const std::string name = "test_map_services_relative_" + std::to_string(::getpid());
  const auto written = [](const std::string& message) {
    const size_t to = message.find(" to ");
    return to == std::string::npos ? fs::path() : fs::path(message.substr(to + 4));
  };

  const SaveMap::Response map = saveMap(name + ".pcd");
  ASSERT_TRUE(map.success) << map.message;
  const fs::path map_path = written(map.message);
  test::RemoveOnExit remove_map{map_path.string()};
  EXPECT_TRUE(map_path.is_absolute()) << map.message;
  EXPECT_EQ(map_path.filename(), name + ".pcd") << map.message;
  EXPECT_TRUE(fs::is_regular_file(map_path)) << map.message;

  SaveTrajectory trajectory;
  trajectory.request.path = "./" + name + ".txt";
  ASSERT_TRUE(ros::service::call(kServices + "save_trajectory", trajectory));
  ASSERT_TRUE(trajectory.response.success) << trajectory.response.message;
  const fs::path trajectory_path = written(trajectory.response.message);
  test::RemoveOnExit remove_trajectory{trajectory_path.string()};
  EXPECT_TRUE(trajectory_path.is_absolute()) << trajectory.response.message;
  EXPECT_EQ(trajectory_path, map_path.parent_path() / (name + ".txt")) << trajectory.response.message;
  EXPECT_TRUE(fs::is_regular_file(trajectory_path)) << trajectory.response.message;
}

TEST_F(MapServicesTest, AFailedSaveSaysWhyAndLeavesTheOldFile)
{
  const SaveMap::Response missing = saveMap("/nonexistent_directory_of_test_map_services/map.pcd");
  EXPECT_FALSE(missing.success);
  EXPECT_NE(missing.message.find("No such file or directory"), std::string::npos) << missing.message;

  const SaveMap::Response unknown = saveMap((dir_ / "map.xyz").string());
  EXPECT_FALSE(unknown.success);
  EXPECT_NE(unknown.message.find("pcd or .ply"), std::string::npos) << unknown.message;
  EXPECT_FALSE(saveMap((dir_ / "map.pcd").string(), "obj").success);
  EXPECT_FALSE(saveMap((dir_ / "map.pcd").string(), "", -1.0).success);

  const fs::path path = dir_ / "map.pcd";
  ASSERT_TRUE(saveMap(path.string()).success);
  const std::string old = readFile(path);
  // Unwritable: a read-only directory stops anyone but root, a directory where the temporary file
  // goes stops root too.
  fs::create_directory(path.string() + ".tmp");
  fs::permissions(dir_, fs::perms::owner_read | fs::perms::owner_exec);
  const SaveMap::Response failed = saveMap(path.string());
  EXPECT_FALSE(failed.success);
  EXPECT_NE(failed.message.find("map.pcd.tmp"), std::string::npos) << failed.message;
  EXPECT_EQ(readFile(path), old);

  SaveTrajectory trajectory;
  trajectory.request.path = path.string();
  ASSERT_TRUE(ros::service::call(kServices + "save_trajectory", trajectory));
  EXPECT_FALSE(trajectory.response.success);
  EXPECT_FALSE(trajectory.response.message.empty());
  EXPECT_EQ(readFile(path), old);
  fs::permissions(dir_, fs::perms::owner_all);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_map_services");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
