// replay.launch on two loops of the simulated room whose second loop skips a stretch of the path
// (simulate_bag --skip): the camera jumps ahead, the odometry loses track and restarts from its last
// good pose, off by the motion it missed. The map accumulator must relocalize: /diagnostics says
// relocalizing, then not, with more loops closed; the room is not mapped a second time (the map's
// keyframes stay those of the first loop), and the corrected camera pose at the end, tf map ->
// camera, agrees with the ground truth. map_bag on the same bag keeps one trajectory segment when
// relocalized, and writes the frames no loop placed to a segment of their own when not.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <kinect_mapping/trajectory.h>

#include "paused_replay.h"
#include "ros_test_support.h"
#include "tum_datasets.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
// Two loops of the scripted path (30 s each) at 6 Hz (rendering takes ~50 ms a frame under load;
// the odometry tracks the loop at that rate, map_bag's loop closure test maps it at 6 Hz too). The
// second loop skips 8 s of path time from 32 s: the camera jumps 1.85 m ahead and turns 60 deg,
// far more than registration's max_translation per frame, so the odometry loses track; and more
// than the normal loop bounds (candidate_radius 1 m, 45 deg), within the relocalization bounds of
// mapping.yaml (3 m, 90 deg). A 4 s skip from 38 s (1 m, 32 deg) relocalizes within the normal
// bounds already.
constexpr double kDuration = 60.0;
constexpr double kFrameRate = 6.0;
constexpr double kSkipStart = 32.0;
constexpr double kSkipSeconds = 8.0;
// simulate_bag stamps path time t at 1 s + t.
constexpr double kFirstStamp = 1.0;
constexpr double kLoopEnd = kFirstStamp + 30.0;
constexpr double kSkipEnd = kFirstStamp + kSkipStart + kSkipSeconds;
const double kLastStamp = kFirstStamp + (std::ceil(kDuration * kFrameRate - 1e-6) - 1.0) / kFrameRate;
// The map's keyframes at the end may exceed the first loop's by this many: the second pass
// revisits, it does not map the room again.
constexpr size_t kFewKeyframes = 4;
// The camera frame of the bag's images, of which the ground truth is.
const std::string kCamera = "camera_rgb_optical_frame";
const std::string kMapStatus = "/mapping/map_accumulator: map";

std::string groundTruthPath(const std::string& bag)
{
  return bag + ".groundtruth.txt";
}

// Writes the bag and its ground truth with simulate_bag and prints the bag's path (the .test
// file's param command reads it); returns the exit status.
int prepareBag(const std::string& bag)
{
  const fs::path log = bag + ".log";
  // The basic sensor model, uncompressed: the test is of relocalization, not of the sensor, and
  // the bag renders and writes faster.
  char arguments[256];
  std::snprintf(arguments, sizeof(arguments),
                " --duration %g --rate %g --skip %g:%g --depth-encoding 32FC1 --noise-model basic --compression none"
                " --groundtruth ",
                kDuration, kFrameRate, kSkipStart, kSkipSeconds);
  const int status = runCommand(toolPath("simulate_bag") + " --output " + bag + arguments + groundTruthPath(bag), log);
  if (status != 0)
    std::fprintf(stderr, "test_relocalization: simulate_bag failed (exit status %d):\n%s", status,
                 readText(log).c_str());
  fs::remove(log);
  if (status == 0) std::printf("%s", bag.c_str());
  return status;
}

// One "map" status of the map accumulator on /diagnostics, at the simulated time it was sent.
struct MapStatus
{
  double stamp = 0.0;
  bool relocalizing = false;
  size_t keyframes = 0, loops_closed = 0, revisits = 0, graph_keyframes = 0;
};
}  // namespace

TEST(Relocalization, LostTrackingIsRelocalizedByLoopClosure)
{
  ros::NodeHandle nh;
  std::string bag;
  ASSERT_TRUE(nh.getParam("/test_relocalization_bag", bag)) << "test_relocalization.test sets /test_relocalization_bag";
  ASSERT_TRUE(fs::exists(bag)) << bag;
  const Trajectory truth = readTumTrajectory(groundTruthPath(bag));
  ASSERT_FALSE(truth.empty());

  std::mutex mutex;
  std::vector<double> lost_stamps;  // odometry that says lost (a huge covariance)
  nav_msgs::OdometryConstPtr first_tracked, last_tracked;
  int odoms = 0;
  double last_stamp = 0.0;
  const auto on_odom = [&](const nav_msgs::OdometryConstPtr& odom) {
    std::lock_guard<std::mutex> lock(mutex);
    last_stamp = odom->header.stamp.toSec();
    ++odoms;
    if (odom->pose.covariance[0] >= 1.0)
    {
      lost_stamps.push_back(last_stamp);
      return;
    }
    if (!first_tracked) first_tracked = odom;
    last_tracked = odom;
  };
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>("/mapping/odom", 300, on_odom);
  std::vector<MapStatus> statuses;
  ros::Subscriber diagnostics_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArrayConstPtr& array) {
        for (const diagnostic_msgs::DiagnosticStatus& status : array->status)
        {
          if (status.name != kMapStatus) continue;
          MapStatus figures;
          figures.stamp = array->header.stamp.toSec();
          for (const diagnostic_msgs::KeyValue& value : status.values)
          {
            if (value.key == "relocalizing") figures.relocalizing = value.value == "true";
            if (value.key == "keyframes") figures.keyframes = std::stoull(value.value);
            if (value.key == "loops_closed") figures.loops_closed = std::stoull(value.value);
            if (value.key == "revisits") figures.revisits = std::stoull(value.value);
            if (value.key == "graph_keyframes") figures.graph_keyframes = std::stoull(value.value);
          }
          std::lock_guard<std::mutex> lock(mutex);
          statuses.push_back(figures);
        }
      });
  // What the chain says about losing track and relocalizing, for the record.
  std::vector<std::string> chain_log;
  const auto on_log = [&](const rosgraph_msgs::LogConstPtr& log) {
    if (log->name.find("mapping_manager") == std::string::npos) return;
    bool wanted = false;
    for (const char* text : {"restarting from this frame", "elocaliz", "lost track", "No loop closed", "Loop closed"})
      wanted |= log->msg.find(text) != std::string::npos;
    if (!wanted) return;
    std::lock_guard<std::mutex> lock(mutex);
    chain_log.push_back(std::to_string(log->header.stamp.toSec()) + " " + log->msg);
  };
  ros::Subscriber log_sub = nh.subscribe<rosgraph_msgs::Log>("/rosout", 1000, on_log);
  // The whole bag's transforms: the final pose is looked up at the last frame's stamp.
  tf2_ros::Buffer buffer(ros::Duration(2 * kDuration));
  tf2_ros::TransformListener listener(buffer);

  const ros::WallTime start = ros::WallTime::now();
  Isometry T_base_camera;
  ASSERT_TRUE(resumePausedReplay(buffer, kCamera, &T_base_camera));

  // Until the chain is at the bag's end (the last frame or two may be dropped while one is in
  // work), then until the map accumulator's worker has taken every keyframe: its pose graph stops
  // growing between two statuses.
  const bool at_end = waitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return last_stamp >= kLastStamp - 0.5;
      },
      kDuration + 30);
  EXPECT_TRUE(at_end) << "the odometry reached only " << last_stamp << " s of the bag's " << kLastStamp << " s";
  const auto settled = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    const size_t n = statuses.size();
    return n >= 3 && statuses[n - 1].stamp >= kLastStamp - 0.5 &&
           statuses[n - 1].graph_keyframes == statuses[n - 2].graph_keyframes &&
           statuses[n - 2].graph_keyframes == statuses[n - 3].graph_keyframes;
  };
  EXPECT_TRUE(waitFor(settled, 20)) << "the map accumulator is still taking keyframes";
  const double wall_seconds = (ros::WallTime::now() - start).toSec();

  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_TRUE(first_tracked && last_tracked) << "no tracked odometry";
  ASSERT_FALSE(statuses.empty()) << "no status " << kMapStatus << " on /diagnostics";
  for (const std::string& line : chain_log) std::printf("relocalization: chain at %s\n", line.c_str());
  std::string lost;
  for (double stamp : lost_stamps) lost += " " + std::to_string(stamp);
  std::printf("relocalization: %d odometry messages of the bag's %zu frames, %zu lost, at%s\n", odoms, truth.size(),
              lost_stamps.size(), lost.c_str());

  // The loss: a lost frame just after the skip.
  bool lost_at_skip = false;
  for (double stamp : lost_stamps) lost_at_skip |= stamp >= kSkipEnd - 1e-6 && stamp < kSkipEnd + 1.0;
  EXPECT_TRUE(lost_at_skip) << "the odometry should lose track at the skip, " << kSkipEnd << " s";

  // The map's figures: at the end of the first loop (the first status 2 s of the path after it:
  // the worker may lag a little, and the camera is then where it started), before the loss,
  // while relocalizing and at the end.
  const MapStatus* first_loop = nullptr;
  const MapStatus* before_loss = nullptr;  // the last status before relocalizing
  const MapStatus* relocalizing = nullptr;
  const MapStatus* relocalized = nullptr;
  for (const MapStatus& status : statuses)
  {
    if (!first_loop && status.stamp >= kLoopEnd + 2.0) first_loop = &status;
    if (!relocalizing && status.relocalizing) relocalizing = &status;
    if (!relocalizing) before_loss = &status;
    if (relocalizing && !relocalized && !status.relocalizing) relocalized = &status;
  }
  const MapStatus& end = statuses.back();
  const auto describe = [](const char* what, const MapStatus* status) {
    if (!status)
      std::printf("relocalization: map %s: none\n", what);
    else
      std::printf("relocalization: map %s (at %.2f s): %zu keyframes, %zu in the pose graph, %zu loops, "
                  "%zu revisits%s\n",
                  what, status->stamp, status->keyframes, status->graph_keyframes, status->loops_closed,
                  status->revisits, status->relocalizing ? ", relocalizing" : "");
  };
  describe("after the first loop", first_loop);
  describe("before relocalizing", before_loss);
  describe("first relocalizing", relocalizing);
  describe("relocalized", relocalized);
  describe("at the end", &end);

  ASSERT_NE(first_loop, nullptr) << "no status after the first loop";
  EXPECT_NE(relocalizing, nullptr) << "/diagnostics never said relocalizing true";
  EXPECT_NE(relocalized, nullptr) << "/diagnostics never said relocalizing false after true";
  if (relocalizing && relocalized)
  {
    EXPECT_GE(relocalizing->stamp, kSkipEnd - 1e-6) << "relocalizing before the skip";
    EXPECT_GT(relocalized->loops_closed, relocalizing->loops_closed) << "relocalization ended without a loop closed";
  }
  EXPECT_GT(end.loops_closed, before_loss ? before_loss->loops_closed : 0) << "no loop closed after the loss";
  EXPECT_FALSE(end.relocalizing);
  EXPECT_LE(end.keyframes, first_loop->keyframes + kFewKeyframes) << "the second loop mapped the room again";

  // The last tracked frame's camera pose in the map, against the ground truth aligned at the first
  // tracked frame (where map = odom, and odom is the base's first pose).
  const auto truthAt = [&](double stamp) -> const StampedPose* {
    for (const StampedPose& pose : truth)
      if (std::abs(pose.timestamp - stamp) < 1e-4) return &pose;
    return nullptr;
  };
  const StampedPose* truth_first = truthAt(first_tracked->header.stamp.toSec());
  const StampedPose* truth_last = truthAt(last_tracked->header.stamp.toSec());
  ASSERT_TRUE(truth_first && truth_last) << "an odometry stamp is no frame's";
  Isometry T_odom_first_base;
  tf2::fromMsg(first_tracked->pose.pose, T_odom_first_base);
  const Isometry expected = T_odom_first_base * T_base_camera * truth_first->pose.inverse() * truth_last->pose;
  Isometry T_map_camera;
  const ros::Time last = last_tracked->header.stamp;
  std::string error;
  ASSERT_TRUE(waitFor([&] { return buffer.canTransform("map", kCamera, last, &error); }, 5)) << error;
  T_map_camera = tf2::transformToEigen(buffer.lookupTransform("map", kCamera, last));
  Isometry T_odom_last_base;
  tf2::fromMsg(last_tracked->pose.pose, T_odom_last_base);
  const Isometry odometry_only = T_odom_last_base * T_base_camera;
  const double translation = translationError(expected, T_map_camera);
  const double rotation = rotationErrorDeg(expected, T_map_camera);
  std::printf("relocalization: at %.3f s the map's camera is off the ground truth by %.3f m, %.2f deg (the odometry "
              "alone by %.3f m, %.2f deg); %.1f s of wall time from the chain's start\n",
              last_tracked->header.stamp.toSec(), translation, rotation, translationError(expected, odometry_only),
              rotationErrorDeg(expected, odometry_only), wall_seconds);
  EXPECT_LE(translation, 0.05);
  EXPECT_LE(rotation, 3.0);
}

namespace
{
// The stamps of a TUM trajectory file.
std::vector<double> stampsOf(const fs::path& path)
{
  std::vector<double> stamps;
  for (const StampedPose& pose : readTumTrajectory(path.string())) stamps.push_back(pose.timestamp);
  return stamps;
}
}  // namespace

TEST(Relocalization, MapBagKeepsOneSegmentWhenRelocalizedAndSplitsOffWhatNoLoopPlaced)
{
  ros::NodeHandle nh;
  std::string bag;
  ASSERT_TRUE(nh.getParam("/test_relocalization_bag", bag));
  ASSERT_TRUE(fs::exists(bag)) << bag;
  const fs::path dir = fs::path(bag).replace_extension("map_bag");
  struct RemoveDir
  {
    fs::path path;
    ~RemoveDir() { fs::remove_all(path); }
  } remove_dir{dir};
  const auto mapBag = [&](const std::string& name, const std::string& config) {
    std::string arguments = " --bag " + bag + " --output " + (dir / name).string();
    if (!config.empty())
    {
      writeText(dir / (name + ".yaml"), config);
      arguments += " --config " + (dir / (name + ".yaml")).string();
    }
    fs::create_directories(dir);
    const int status = runCommand(toolPath("map_bag") + arguments, dir / (name + ".log"));
    EXPECT_EQ(status, 0) << readText(dir / (name + ".log"));
    return readText(dir / name / "summary.json");
  };

  const std::string relocalized = mapBag("relocalized", "");
  EXPECT_NE(relocalized.find("\"segments\": 1,"), std::string::npos) << relocalized;
  EXPECT_FALSE(fs::exists(dir / "relocalized" / "trajectory_segments"));
  const std::vector<double> placed = stampsOf(dir / "relocalized" / "trajectory.txt");
  ASSERT_FALSE(placed.empty());
  EXPECT_GE(placed.back(), kLastStamp - 0.5) << "the frames after the loss are not in trajectory.txt";

  // Without the relocalization bounds no loop places the keyframes after the loss (see
  // test_keyframe_mapper AFarLossIsRelocalizedWithinTheRelocalizationBounds).
  const std::string waiting = mapBag("waiting",
                                     "map_accumulator:\n"
                                     "  loop_closure:\n"
                                     "    relocalization_radius: 0.0\n"
                                     "    relocalization_max_angle_deg: 0.0\n"
                                     "    relocalization_max_candidates: 0\n");
  EXPECT_NE(waiting.find("\"segments\": 2,"), std::string::npos) << waiting;
  const std::vector<double> main = stampsOf(dir / "waiting" / "trajectory.txt");
  const std::vector<double> after_loss = stampsOf(dir / "waiting" / "trajectory_segments" / "01.txt");
  ASSERT_FALSE(main.empty());
  ASSERT_FALSE(after_loss.empty()) << "no trajectory_segments/01.txt";
  EXPECT_LT(main.back(), kSkipEnd) << "frames after the loss were mixed into trajectory.txt";
  EXPECT_GE(after_loss.front(), kSkipEnd - 1e-6);
  EXPECT_GE(after_loss.back(), kLastStamp - 0.5);
  std::printf("relocalization: map_bag: %zu poses in one segment when relocalized; %zu + %zu in two when not\n",
              placed.size(), main.size(), after_loss.size());
}

int main(int argc, char** argv)
{
  if (argc == 3 && std::string(argv[1]) == "--prepare-bag") return prepareBag(argv[2]);
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_relocalization");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int status = RUN_ALL_TESTS();
  // The bag is this run's alone ($(anon) in its name); the player has it open, so removing it is safe.
  std::string bag;
  if (ros::param::get("/test_relocalization_bag", bag))
  {
    fs::remove(bag);
    fs::remove(groundTruthPath(bag));
  }
  return status;
}
