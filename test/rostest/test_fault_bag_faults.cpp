// make_fault_bag's faults of a real recording (--blackout, --wall, --swap-stamps, --drop, --pause)
// through its command line, and map_bag on such a bag: the bag must hold what the flags ask for,
// and the mapping must skip or leave untracked the frames without the room in view, drop the frame
// whose stamp went back instead of restarting, and track the rest at the ground truth's poses.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/types.h>

namespace fs = std::filesystem;
using namespace kinect_mapping;

namespace
{
constexpr double kPeriod = 1.0 / 15.0;  // the path frames' spacing

// The tools are built next to this test, in the package's devel lib directory.
std::string toolPath(const std::string& name)
{
  return (fs::read_symlink("/proc/self/exe").parent_path() / name).string();
}

std::string readFile(const fs::path& path)
{
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A number of summary.json, which map_bag writes one key per line; NaN when it is missing.
double jsonNumber(const std::string& json, const std::string& key)
{
  std::smatch match;
  if (!std::regex_search(json, match, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return std::nan("");
  return std::stod(match[1]);
}

double angleDeg(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }

// One depth image of the bag, with its announcement and what the messages before it said.
struct BagFrame
{
  std::string name, expect, warning;
  double received = 0.0;  // bag time
  double stamp = 0.0;     // header stamp
  std::string encoding;
  size_t zero_pixels = 0, pixels = 0;
  double min_mm = 0.0, max_mm = 0.0;  // over the non-zero pixels (16UC1)
};

struct FaultBag
{
  std::vector<BagFrame> frames;
  std::map<std::string, size_t> messages;  // by topic
  Trajectory truth;                        // /tf world -> camera_groundtruth, by stamp
};

FaultBag readFaultBag(const std::string& path)
{
  FaultBag bag;
  rosbag::Bag input(path, rosbag::bagmode::Read);
  BagFrame frame;
  for (const rosbag::MessageInstance& m : rosbag::View(input))
  {
    ++bag.messages[m.getTopic()];
    if (const auto fault = m.instantiate<std_msgs::String>())
    {
      frame = BagFrame();
      std::stringstream fields(fault->data);
      std::getline(fields, frame.name, ';');
      std::getline(fields, frame.expect, ';');
      std::getline(fields, frame.warning);
    }
    else if (const auto tf = m.instantiate<tf2_msgs::TFMessage>())
    {
      for (const geometry_msgs::TransformStamped& transform : tf->transforms)
        if (transform.child_frame_id == "camera_groundtruth")
          bag.truth.push_back({transform.header.stamp.toSec(), tf2::transformToEigen(transform)});
    }
    else if (const auto image = m.instantiate<sensor_msgs::Image>())
    {
      frame.received = m.getTime().toSec();
      frame.stamp = image->header.stamp.toSec();
      frame.encoding = image->encoding;
      const uint16_t* depth = reinterpret_cast<const uint16_t*>(image->data.data());
      frame.pixels = image->data.size() / 2;
      frame.min_mm = 1e9;
      for (size_t i = 0; i < frame.pixels; ++i)
      {
        if (depth[i] == 0)
        {
          ++frame.zero_pixels;
          continue;
        }
        frame.min_mm = std::min(frame.min_mm, static_cast<double>(depth[i]));
        frame.max_mm = std::max(frame.max_mm, static_cast<double>(depth[i]));
      }
      bag.frames.push_back(frame);
    }
  }
  return bag;
}

// Stamps as trajectory.txt prints them (microseconds), for looking frames up.
long micros(double stamp) { return std::lround(stamp * 1e6); }

// "3-5, 9": path frame numbers, increasing, as runs.
std::string ranges(const std::vector<long>& frames)
{
  std::string text;
  for (size_t i = 0; i < frames.size();)
  {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    text += (text.empty() ? "" : ", ") + std::to_string(frames[i]) + (j > i ? "-" + std::to_string(frames[j]) : "");
    i = j + 1;
  }
  return text;
}

class FaultBagFaultsTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    char pattern[] = "/tmp/test_fault_bag_faults.XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
    for (const char* tool : {"make_fault_bag", "map_bag"})
      ASSERT_TRUE(fs::exists(toolPath(tool))) << toolPath(tool) << " is missing: build the tools first "
                                              << "(scripts/build.sh make_fault_bag map_bag)";
  }

  void TearDown() override
  {
    // A failed test keeps its bags and outputs for a look.
    if (HasFailure())
      std::printf("outputs kept in %s\n", dir_.c_str());
    else
      fs::remove_all(dir_);
  }

  // Runs a tool; returns its exit status and prints its output.
  int run(const std::string& tool, const std::string& arguments, int expected = 0)
  {
    const std::string log = (dir_ / (tool + ".log")).string();
    const std::string command = toolPath(tool) + " " + arguments + " >" + log + " 2>&1";
    const int status = std::system(command.c_str());
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::printf("$ %s\n%s", command.c_str(), readFile(log).c_str());
    if (code != expected) std::printf("(exit status %d)\n", code);
    return code;
  }

  fs::path dir_;
};

TEST_F(FaultBagFaultsTest, MapBagSkipsTheFaultsAndTracksTheRest)
{
  // 12 s of path, 180 path frames: frames 30-39 blacked out, 60-64 a wall (a third of a second,
  // longer than the odometry's max_lost_frames), 90 and 91 (path time 6 s) with their stamps
  // swapped, 100-102 not written.
  constexpr long kWallFrames = 5;
  const fs::path bag_path = dir_ / "faults.bag", out = dir_ / "out";
  ASSERT_EQ(run("make_fault_bag", "--output " + bag_path.string() + " --blackout 30:10 --wall 60:" +
                                      std::to_string(kWallFrames) + " --swap-stamps 6.0 --drop 100:3"),
            0);
  EXPECT_FALSE(fs::exists(bag_path.string() + ".tmp"));
  const FaultBag bag = readFaultBag(bag_path.string());

  // What the bag holds: every path frame but the dropped ones, in path order.
  ASSERT_EQ(bag.frames.size(), 177u);
  for (const char* topic : {"/camera/depth/image_raw", "/camera/depth/camera_info", "/fault", "/tf"})
    EXPECT_EQ(bag.messages.at(topic), 177u) << topic;
  EXPECT_EQ(bag.truth.size(), 177u);
  const auto pathFrame = [](size_t i) { return static_cast<long>(i) + (i >= 100 ? 3 : 0); };
  for (size_t i = 0; i < bag.frames.size(); ++i)
  {
    const BagFrame& frame = bag.frames[i];
    const long k = pathFrame(i);
    SCOPED_TRACE("path frame " + std::to_string(k) + " (" + frame.name + ")");
    // Received at its path time; stamped at it too, but for the swapped pair.
    EXPECT_NEAR(frame.received, 1000.0 + k * kPeriod, 0.005);
    const long stamp_frame = k == 90 ? 91 : k == 91 ? 90 : k;
    EXPECT_NEAR(frame.stamp, 1000.0 + stamp_frame * kPeriod, 1e-6);
    EXPECT_EQ(frame.encoding, "16UC1");
    if (k >= 30 && k < 40)
    {
      EXPECT_EQ(frame.expect, "dropped");
      EXPECT_EQ(frame.zero_pixels, frame.pixels) << "a blackout frame holds depth";
      EXPECT_EQ(frame.warning, k == 30 ? "0 finite with a normal" : "");
    }
    else if (k >= 60 && k < 60 + kWallFrames)
    {
      EXPECT_EQ(frame.expect, "untracked");
      // The wall fills the view at 1.5 m, with the Kinect's noise and quantization.
      EXPECT_EQ(frame.zero_pixels, 0u);
      EXPECT_GT(frame.min_mm, 1450.0);
      EXPECT_LT(frame.max_mm, 1550.0);
    }
    else
    {
      EXPECT_EQ(frame.expect, k == 91 ? "dropped" : "tracked");
      EXPECT_LT(frame.zero_pixels, frame.pixels / 2) << "a path frame without its depth";
    }
  }
  EXPECT_EQ(bag.frames[91].warning, "out of order");
  EXPECT_NE(bag.frames[100].name.find("after 3 dropped frames"), std::string::npos) << bag.frames[100].name;

  ASSERT_EQ(run("map_bag", "--bag " + bag_path.string() + " --output " + out.string() + " --method icp"), 0);
  const std::string summary = readFile(out / "summary.json");
  EXPECT_EQ(jsonNumber(summary, "frames"), 177) << summary;
  // The blackout's 10 frames have no point to register, the late frame of the swap is dropped.
  EXPECT_EQ(jsonNumber(summary, "skipped"), 11) << summary;
  const long expect_tracked = 177 - 10 - kWallFrames - 1;
  EXPECT_EQ(jsonNumber(summary, "tracked"), expect_tracked) << summary;

  const Trajectory estimate = readTumTrajectory((out / "trajectory.txt").string());
  ASSERT_GT(estimate.size(), 10u);
  std::set<long> tracked;
  for (size_t i = 0; i < estimate.size(); ++i)
  {
    tracked.insert(micros(estimate[i].timestamp));
    if (i == 0) continue;
    EXPECT_GT(estimate[i].timestamp, estimate[i - 1].timestamp) << "trajectory.txt line " << i + 1;
    // A restart would put the camera back at the first pose (the odometry at the identity).
    const Isometry from_first = estimate.front().pose.inverse() * estimate[i].pose;
    EXPECT_FALSE(from_first.translation().norm() < 1e-6 && angleDeg(from_first) < 1e-4)
        << "back at the first pose at " << estimate[i].timestamp;
    // The path moves at most 2 cm a frame: no jump, even over a gap.
    const Isometry step = estimate[i - 1].pose.inverse() * estimate[i].pose;
    const double gap = estimate[i].timestamp - estimate[i - 1].timestamp;
    EXPECT_LT(step.translation().norm(), 0.02 + 0.5 * gap) << "a jump at " << estimate[i].timestamp;
  }
  // The frames announced tracked are in the trajectory, the others are not.
  std::vector<long> missing, extra;
  int announced_tracked = 0;
  for (size_t i = 0; i < bag.frames.size(); ++i)
  {
    const bool is_tracked = tracked.count(micros(bag.frames[i].stamp)) > 0;
    if (bag.frames[i].expect == "tracked")
    {
      ++announced_tracked;
      if (!is_tracked) missing.push_back(pathFrame(i));
    }
    else if (is_tracked)
      extra.push_back(pathFrame(i));
  }
  EXPECT_EQ(announced_tracked, expect_tracked);
  EXPECT_TRUE(missing.empty()) << "path frames announced tracked, not in trajectory.txt: " << ranges(missing);
  EXPECT_TRUE(extra.empty()) << "path frames in trajectory.txt, announced not to be tracked: " << ranges(extra);
  EXPECT_EQ(static_cast<long>(estimate.size()), expect_tracked);

  // Each tracked frame at the pose its image was rendered from (/tf at the image's stamp).
  const AteResult ate = computeAte(bag.truth, estimate);
  EXPECT_EQ(ate.matches.size(), estimate.size());
  std::printf("ATE over %zu frames: rmse %.4f m, max %.4f m\n", ate.matches.size(), ate.rmse, ate.max);
  EXPECT_LT(ate.rmse, 0.02);
  EXPECT_LT(ate.max, 0.05);
  // The last pose from the first, against the truth's.
  std::map<long, Isometry> truth;
  for (const StampedPose& pose : bag.truth) truth[micros(pose.timestamp)] = pose.pose;
  ASSERT_TRUE(truth.count(micros(estimate.front().timestamp)) && truth.count(micros(estimate.back().timestamp)));
  const Isometry truth_motion =
      truth[micros(estimate.front().timestamp)].inverse() * truth[micros(estimate.back().timestamp)];
  const Isometry estimate_motion = estimate.front().pose.inverse() * estimate.back().pose;
  const Isometry error = truth_motion.inverse() * estimate_motion;
  std::printf("final pose (%.3f s, %.3f m from the first) off the truth by %.4f m, %.3f deg\n",
              estimate.back().timestamp - estimate.front().timestamp, truth_motion.translation().norm(),
              error.translation().norm(), angleDeg(error));
  EXPECT_LT(error.translation().norm(), 0.1);
  EXPECT_LT(angleDeg(error), 3.0);
}

// A second of blank wall (15 frames, noisy as the Kinect's): no wall frame becomes the keyframe
// the odometry restarts from, so every room frame after it is tracked in the one segment.
TEST_F(FaultBagFaultsTest, ASecondOfWallLeavesOneSegment)
{
  const fs::path bag_path = dir_ / "wall.bag", out = dir_ / "wall";
  ASSERT_EQ(run("make_fault_bag", "--output " + bag_path.string() + " --seconds 12 --wall 60:15"), 0);
  ASSERT_EQ(run("map_bag", "--bag " + bag_path.string() + " --output " + out.string() + " --method icp"), 0);
  const std::string summary = readFile((out / "summary.json").string());
  EXPECT_EQ(jsonNumber(summary, "segments"), 1) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracked"), 165) << summary;  // the 180 path frames but the wall's
  EXPECT_LT(jsonNumber(summary, "ate_rmse"), 0.005) << summary;
}

// Two seconds without a frame while the camera turns 50 deg on: the odometry loses track and
// restarts where nothing was mapped. The camera's return to the start, 30 s into the path, closes
// a loop across the loss that places the segment after it: one segment, every frame but the lost
// ones in it.
TEST_F(FaultBagFaultsTest, AfterALongPauseTheReturnToAMappedPlaceJoinsTheTrajectory)
{
  const fs::path bag_path = dir_ / "long_pause.bag", out = dir_ / "long_pause";
  ASSERT_EQ(run("make_fault_bag", "--output " + bag_path.string() + " --seconds 36 --rate 6 --pause 24:2"), 0);
  ASSERT_EQ(run("map_bag", "--bag " + bag_path.string() + " --output " + out.string() + " --method icp"), 0);
  const std::string summary = readFile((out / "summary.json").string());
  EXPECT_EQ(jsonNumber(summary, "segments"), 1) << summary;
  EXPECT_GE(jsonNumber(summary, "tracked"), jsonNumber(summary, "frames") - 5) << summary;
  EXPECT_LT(jsonNumber(summary, "ate_rmse"), 0.01) << summary;
  EXPECT_FALSE(fs::exists(out / "trajectory_segments"));
}

// A pause keeps the camera moving: the frames after it come later, at the path time they show.
TEST_F(FaultBagFaultsTest, APauseDelaysTheFramesAfterIt)
{
  const fs::path bag_path = dir_ / "pause.bag";
  ASSERT_EQ(
      run("make_fault_bag", "--output " + bag_path.string() + " --pause 20:6 --drop 30:1 --seconds 10 --no-noise"), 0);
  const FaultBag bag = readFaultBag(bag_path.string());
  // Path frames k < 20 at k / 15 s, the others 6 s later, up to 10 s of path time: 60 frames, 59 written.
  ASSERT_EQ(bag.frames.size(), 59u);
  for (size_t i = 0; i < bag.frames.size(); ++i)
  {
    const long k = static_cast<long>(i) + (i >= 30 ? 1 : 0);
    const double path_time = k * kPeriod + (k >= 20 ? 6.0 : 0.0);
    EXPECT_NEAR(bag.frames[i].stamp, 1000.0 + path_time, 1e-6) << "path frame " << k;
    EXPECT_NEAR(bag.frames[i].received, 1000.0 + path_time, 0.005) << "path frame " << k;
  }
  const BagFrame& after = bag.frames[20];
  EXPECT_NE(after.name.find("after a pause of 6 s"), std::string::npos) << after.name;
  // 6 s of motion: the odometry may lose track, and warns of the gap.
  EXPECT_EQ(after.expect, "either");
  EXPECT_EQ(after.warning, "no frame for");
  EXPECT_EQ(bag.frames[23].expect, "steps");
  EXPECT_NE(bag.frames[30].name.find("after 1 dropped frame"), std::string::npos) << bag.frames[30].name;
  // The ground truth is where the camera is on the path at that time.
  ASSERT_EQ(bag.truth.size(), bag.frames.size());
  for (size_t i = 0; i < bag.truth.size(); ++i)
  {
    const Isometry expected = scriptedCameraPose(bag.truth[i].timestamp - 1000.0);
    EXPECT_TRUE(bag.truth[i].pose.isApprox(expected, 1e-4)) << "/tf at " << bag.truth[i].timestamp;
  }
}

TEST_F(FaultBagFaultsTest, BadFaultFlagsAreUsageErrors)
{
  const std::string out = " --output " + (dir_ / "bad.bag").string();
  for (const char* flags :
       {"--blackout 5", "--wall x:3", "--drop 3:0", "--drop -1:2", "--blackout 2:3:4", "--pause 3", "--pause 3:0",
        "--pause 3:x", "--swap-stamps x", "--swap-stamps -1", "--blackout 30:10 --wall 35:5",
        "--swap-stamps 2 --drop 31:1", "--blackout 300:10 --seconds 5", "--seconds 5", "--rate 0 --drop 1:1",
        "--drop 1:1 --seconds 0", "--pause 31:2 --swap-stamps 2"})
  {
    EXPECT_EQ(run("make_fault_bag", flags + out, 2), 2) << flags;
    EXPECT_FALSE(fs::exists(dir_ / "bad.bag")) << flags;
  }
}
}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
