// replay.launch with use_sim_time, looping a simulated 30 Hz bag: at the stamp of every tracked
// frame, tf answers map -> camera_depth_optical_frame (map -> odom -> base_link -> camera_link ->
// optical frame), in agreement with the odometry and map -> odom; each loop (time jumping back) restarts the
// odometry and the map with a warning or two instead of a flood, and nothing in the log speaks of
// extrapolation.
#include <atomic>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <mutex>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "paused_replay.h"
#include "ros_test_support.h"
#include "tum_datasets.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
const std::string kCamera = "camera_depth_optical_frame";
// The bag's last stamp (simulate_bag starts at 1 s), and how far the chain may lag behind it.
constexpr double kBagEnd = 4.0;
constexpr double kLag = 1.0;

// Writes a 3 s bag of the simulated loop to `bag` with simulate_bag and prints its path (the
// .test file's param command reads it); returns the exit status.
int prepareBag(const std::string& bag)
{
  const fs::path log = bag + ".log";
  // The basic sensor model, uncompressed: the test is of tf through the jumps back, and a chain
  // that lags less behind the 30 Hz bag leaves fewer frames of one pass to finish after the next began.
  const int status = runCommand(toolPath("simulate_bag") + " --output " + bag +
                                    " --duration 3 --rate 30 --depth-encoding 32FC1 --noise-model basic --compression none",
                                log);
  if (status != 0)
    std::fprintf(stderr, "test_tf_replay: simulate_bag failed (exit status %d):\n%s", status, readText(log).c_str());
  fs::remove(log);
  if (status == 0) std::printf("%s", bag.c_str());
  return status;
}

bool near(const Isometry& a, const Isometry& b)
{
  return (a.translation() - b.translation()).norm() < 1e-4 && (a.linear() - b.linear()).norm() < 1e-4;
}
}  // namespace

TEST(TfReplay, MapToCameraAtEveryFrameThroughLoops)
{
  ros::NodeHandle nh;
  std::string bag;
  ASSERT_TRUE(nh.getParam("/test_tf_replay_bag", bag)) << "test_tf_replay.test sets /test_tf_replay_bag";
  ASSERT_TRUE(fs::exists(bag)) << bag;
  const RemoveOnExit remove_bag{bag};
  bool sim_time = false;
  ASSERT_TRUE(nh.getParam("/use_sim_time", sim_time) && sim_time) << "replay.launch sets use_sim_time";

  std::mutex mutex;
  // Each tracked odometry with the number of loops seen when it arrived.
  std::deque<std::pair<nav_msgs::OdometryConstPtr, int>> odoms;
  int loops = 0, tracked_after_last_loop = 0;
  ros::Time last_stamp;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>("/mapping/odom", 300, [&](const nav_msgs::OdometryConstPtr& odom) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!last_stamp.isZero() && odom->header.stamp < last_stamp)
    {
      ++loops;
      tracked_after_last_loop = 0;
    }
    last_stamp = odom->header.stamp;
    if (odom->pose.covariance[0] >= 1.0) return;
    ++tracked_after_last_loop;
    odoms.emplace_back(odom, loops);
  });
  std::vector<std::string> extrapolation, chain_warnings;
  ros::Subscriber log_sub = nh.subscribe<rosgraph_msgs::Log>("/rosout", 1000, [&](const rosgraph_msgs::LogConstPtr& log) {
    std::lock_guard<std::mutex> lock(mutex);
    if (log->msg.find("xtrapolat") != std::string::npos) extrapolation.push_back(log->name + ": " + log->msg);
    if (log->level >= rosgraph_msgs::Log::WARN && log->name.find("mapping_manager") != std::string::npos)
      chain_warnings.push_back(log->msg);
  });
  // The chain's transforms odom -> base_link and map -> odom as they arrive, by stamp: a later pass
  // of the loop overwrites an earlier one's at the same stamp.
  struct Published
  {
    Isometry latest;
    int passes = 0;  // how many times a transform came at this stamp
  };
  std::map<std::pair<std::string, ros::Time>, Published> published;
  ros::Subscriber tf_sub = nh.subscribe<tf2_msgs::TFMessage>("/tf", 1000, [&](const tf2_msgs::TFMessageConstPtr& message) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const geometry_msgs::TransformStamped& t : message->transforms)
      if (t.child_frame_id == "base_link" || t.child_frame_id == "odom")
      {
        Published& entry = published[{t.child_frame_id, t.header.stamp}];
        entry.latest = tf2::transformToEigen(t);
        ++entry.passes;
      }
  });
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);

  Isometry T_base_camera;
  ASSERT_TRUE(resumePausedReplay(buffer, kCamera, &T_base_camera));

  // Look up every tracked frame's camera pose at its stamp until two loops are done and the third
  // pass has tracked frames too.
  int looked_up = 0, agreed = 0, repeated_stamps = 0;
  std::vector<std::string> unavailable, disagreements;
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(45);
  while (ros::WallTime::now() < deadline)
  {
    nav_msgs::OdometryConstPtr odom;
    int pass_loops = 0;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (loops >= 2 && tracked_after_last_loop >= 10 && odoms.empty()) break;
      if (!odoms.empty())
      {
        std::tie(odom, pass_loops) = odoms.front();
        odoms.pop_front();
      }
    }
    if (!odom)
    {
      ros::WallDuration(0.01).sleep();
      continue;
    }
    const ros::Time stamp = odom->header.stamp;
    ++looked_up;
    Isometry T_odom_base;
    tf2::fromMsg(odom->pose.pose, T_odom_base);
    // A looping bag's stamps repeat: the last frames of one pass, which the chain finishes after
    // the jump back, put transforms at stamps that the next pass reaches again, and a listener
    // keeps the first it got. Only there, and at any stamp that a later pass reached before this
    // frame was looked up, may tf disagree with this pass's odometry.
    if (pass_loops > 0 && stamp.toSec() > kBagEnd - kLag)
    {
      ++repeated_stamps;
      continue;
    }
    // Waits on the wall clock (a timeout on the simulated one stops with the bag) until this pass's
    // odom -> base_link at the frame's stamp has arrived (the one equal to the odometry: an earlier
    // pass's is still there until then) with map -> odom, and then until the listener, served by
    // another thread and cleared by each jump back, answers with it.
    Isometry T_map_odom;
    const bool arrived = waitFor(
        [&] {
          std::lock_guard<std::mutex> lock(mutex);
          const auto base = published.find({"base_link", stamp});
          const auto odom_frame = published.find({"odom", stamp});
          if (base == published.end() || odom_frame == published.end() || !near(base->second.latest, T_odom_base))
            return false;
          T_map_odom = odom_frame->second.latest;
          return true;
        },
        5.0);
    if (!arrived)
    {
      unavailable.push_back("at " + std::to_string(stamp.toSec()) + ": not published");
      continue;
    }
    const Isometry expected = T_map_odom * T_odom_base * T_base_camera;
    Isometry T_map_camera = Isometry::Identity();
    std::string reason, error;
    // Whether the bag looped back while this frame was looked up: the listener, cleared by the
    // jump, then holds the last frames of this pass beside the first of the next and interpolates
    // between them at this stamp.
    bool looped_during_lookup = false;
    const bool agrees = waitFor(
        [&] {
          if (ros::Time::now() < stamp) looped_during_lookup = true;
          if (!buffer.canTransform("map", kCamera, stamp, &error))
          {
            reason = error;
            return false;
          }
          try
          {
            T_map_camera = tf2::transformToEigen(buffer.lookupTransform("map", kCamera, stamp));
          }
          catch (const tf2::TransformException& exception)
          {
            // A jump back may clear the buffer between the check and the lookup.
            reason = exception.what();
            return false;
          }
          reason.clear();
          return near(T_map_camera, expected);
        },
        2.0);
    bool published_twice = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      published_twice = published[{"base_link", stamp}].passes > 1 || published[{"odom", stamp}].passes > 1;
    }
    if (ros::Time::now() < stamp) looped_during_lookup = true;
    if (agrees)
      ++agreed;
    else if (published_twice || looped_during_lookup)
      ++repeated_stamps;  // a later pass has reached this stamp too, or the lookup spanned a jump back
    else if (!reason.empty())
      unavailable.push_back("at " + std::to_string(stamp.toSec()) + ": " + reason);
    else
      disagreements.push_back("at " + std::to_string(stamp.toSec()) + " (pass " + std::to_string(pass_loops + 1) + ") by " +
                              std::to_string((expected.translation() - T_map_camera.translation()).norm()) + " m");
  }

  std::lock_guard<std::mutex> lock(mutex);
  std::printf("tf_replay: %d loops, %d tracked frames looked up, %d agreed with the odometry (%d at repeated stamps or across a jump back, "
              "not compared), %zu unavailable, %zu disagreed, %zu warnings from the chain\n",
              loops, looked_up, agreed, repeated_stamps, unavailable.size(), disagreements.size(), chain_warnings.size());
  for (const std::string& failure : unavailable) std::printf("  lookup failed %s\n", failure.c_str());
  for (const std::string& failure : disagreements) std::printf("  tf disagrees with the odometry %s\n", failure.c_str());
  for (const std::string& warning : chain_warnings) std::printf("  chain: %s\n", warning.c_str());
  EXPECT_GE(loops, 2) << "the bag should have looped twice";
  EXPECT_GE(tracked_after_last_loop, 10) << "the odometry should track again after a loop";
  EXPECT_GT(agreed, 30);
  // The frames around a jump back may miss their transform while listeners clear their buffers.
  EXPECT_LE(unavailable.size(), static_cast<size_t>(2 * loops + 2));
  EXPECT_TRUE(disagreements.empty()) << disagreements.front();
  EXPECT_TRUE(extrapolation.empty()) << extrapolation.front();
  // Each loop: the odometry and the map accumulator say once that time went backwards, the
  // odometry perhaps that it dropped the frames from before the jump.
  EXPECT_LE(chain_warnings.size(), static_cast<size_t>(3 * loops + 3));
}

int main(int argc, char** argv)
{
  if (argc == 3 && std::string(argv[1]) == "--prepare-bag") return prepareBag(argv[2]);
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_tf_replay");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
