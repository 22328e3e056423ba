// replay.launch end to end on a converted dataset: slambook2's ch5 frames, converted by tum_to_bag
// while test_replay.test is read (this binary's --prepare-bag), are played into the chain; the
// odometry must follow pose.txt coarsely, the map must fill, and the bag's ground truth must
// reach tf.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/SetBool.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "ros_test_support.h"
#include "tum_datasets.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
// Writes the ch5 bag to `bag` with tum_to_bag and prints its path (the .test file's param
// command reads it); returns the exit status.
int prepareBag(const std::string& bag)
{
  char pattern[] = "/tmp/test_replay_dataset.XXXXXX";
  if (!::mkdtemp(pattern))
  {
    std::fprintf(stderr, "test_replay: cannot create a temporary directory: %s\n", std::strerror(errno));
    return 1;
  }
  const fs::path dir = pattern;
  int status = 1;
  try
  {
    writeCh5Dataset(dir / "ch5");
    status = runCommand(toolPath("tum_to_bag") + " --dataset " + (dir / "ch5").string() + " --output " + bag + " " +
                            kCh5ConvertArguments,
                        dir / "tum_to_bag.log");
    if (status != 0)
      std::fprintf(stderr, "test_replay: tum_to_bag failed (exit status %d):\n%s", status,
                   readText(dir / "tum_to_bag.log").c_str());
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "test_replay: %s\n", error.what());
  }
  fs::remove_all(dir);
  if (status == 0) std::printf("%s", bag.c_str());
  return status;
}


TEST(Replay, Ch5OdometryFollowsGroundTruthAndTheMapFills)
{
  ros::NodeHandle nh;
  std::string bag;
  ASSERT_TRUE(nh.getParam("/test_replay_bag", bag)) << "test_replay.test sets /test_replay_bag";
  ASSERT_TRUE(fs::exists(bag)) << bag;
  // The bag is this run's alone ($(anon) in its name); the player has it open, so removing it is safe.
  const RemoveOnExit remove_bag{bag};

  std::mutex mutex;
  std::map<double, Isometry> poses;  // by stamp, tracked frames only
  int odoms = 0;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>("/mapping/odom", 100, [&](const nav_msgs::OdometryConstPtr& odom) {
    std::lock_guard<std::mutex> lock(mutex);
    ++odoms;
    Isometry pose;
    tf2::fromMsg(odom->pose.pose, pose);
    if (odom->pose.covariance[0] < 1.0) poses[odom->header.stamp.toSec()] = pose;
  });
  size_t map_points = 0;
  ros::Subscriber map_sub = nh.subscribe<sensor_msgs::PointCloud2>("/mapping/map_cloud", 1, [&](const sensor_msgs::PointCloud2ConstPtr& map) {
    std::lock_guard<std::mutex> lock(mutex);
    map_points = map->width * map->height;
  });
  tf2_ros::Buffer buffer(ros::Duration(60));
  tf2_ros::TransformListener listener(buffer);

  // The player starts paused: resume it once the chain (with fbr_icp's features) listens.
  ASSERT_TRUE(waitFor([] { return hasSubscriber("/camera/depth/image_raw") && hasSubscriber("/mapping/features"); }, 60))
      << "the chain of replay.launch did not subscribe to the bag's depth images";
  ros::WallDuration(1.0).sleep();
  ASSERT_TRUE(ros::service::waitForService("/player/pause_playback", 10000));
  std_srvs::SetBool resume;
  resume.request.data = false;
  ASSERT_TRUE(ros::service::call("/player/pause_playback", resume)) << "cannot resume the player";
  ASSERT_TRUE(resume.response.success) << resume.response.message;

  const bool all = waitFor([&] { std::lock_guard<std::mutex> lock(mutex); return odoms >= kCh5Frames; }, 150);
  std::map<double, Isometry> tracked;
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_TRUE(all) << "only " << odoms << " of " << kCh5Frames << " frames came out as odometry";
    tracked = poses;
  }
  EXPECT_EQ(tracked.size(), static_cast<size_t>(kCh5Frames)) << "every frame should be tracked";
  ASSERT_GE(tracked.size(), 2u);

  // The odometry is of base_link; the camera sits on it at the launch file's static mount.
  std::string error;
  ASSERT_TRUE(waitFor([&] { return buffer.canTransform("base_link", "camera_rgb_optical_frame", ros::Time(0), &error); }, 10))
      << error;
  const Isometry T_base_camera =
      tf2::transformToEigen(buffer.lookupTransform("base_link", "camera_rgb_optical_frame", ros::Time(0)));

  // Relative to the first tracked frame, as test_tum_to_bag compares map_bag's trajectory.
  const Trajectory truth = ch5Poses();
  auto truthAt = [&](double stamp) -> const StampedPose* {
    for (const StampedPose& pose : truth)
      if (std::abs(pose.timestamp - stamp) < 1e-4) return &pose;
    return nullptr;
  };
  const StampedPose* first = truthAt(tracked.begin()->first);
  ASSERT_NE(first, nullptr) << "odometry stamp " << tracked.begin()->first << " is no frame's";
  for (auto it = std::next(tracked.begin()); it != tracked.end(); ++it)
  {
    const StampedPose* pose = truthAt(it->first);
    ASSERT_NE(pose, nullptr) << "odometry stamp " << it->first << " is no frame's";
    const Isometry expected = first->pose.inverse() * pose->pose;
    const Isometry estimated = T_base_camera.inverse() * tracked.begin()->second.inverse() * it->second * T_base_camera;
    const double translation = translationError(expected, estimated);
    const double rotation = rotationErrorDeg(expected, estimated);
    std::printf("replay: frame at %.3f: estimate off by %.3f m, %.2f deg\n", it->first, translation, rotation);
    EXPECT_LE(translation, 0.15) << "at " << it->first;
    EXPECT_LE(rotation, 5.0) << "at " << it->first;
  }

  EXPECT_TRUE(waitFor([&] { std::lock_guard<std::mutex> lock(mutex); return map_points > 20000; }, 10))
      << "map_cloud holds " << map_points << " points";
  // The estimate and the bag's ground truth both reach tf (map -> odom -> camera, world -> truth).
  // canTransform without a timeout: one with a timeout waits on the simulated clock, which stops
  // with the bag.
  EXPECT_TRUE(waitFor([&] { return buffer.canTransform("map", "camera_rgb_optical_frame", ros::Time(0)); }, 10));
  EXPECT_TRUE(waitFor([&] { return buffer.canTransform("world", "camera_groundtruth", ros::Time(0)); }, 10));
}
}  // namespace

int main(int argc, char** argv)
{
  if (argc == 3 && std::string(argv[1]) == "--prepare-bag") return prepareBag(argv[2]);
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_replay");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
