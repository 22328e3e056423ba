// simulate_bag and map_bag end to end, through their command lines as users' scripts call them:
// a rendered bag with exact ground truth is mapped, the trajectory must match the ground truth,
// every output file must have its documented form, and bad input must give a non-zero exit.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <ros/package.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/types.h>
#include <kinect_mapping/xyz_ypr.h>

namespace fs = std::filesystem;
using namespace kinect_mapping;

namespace
{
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

// camera_link -> camera_rgb_optical_frame as camera_frames.launch.xml publishes it by default.
Isometry cameraLinkToRgbOptical()
{
  return fromXyzYpr(0.0, -0.045, 0.0, -M_PI / 2, 0.0, -M_PI / 2);
}

// A number of summary.json, which the tool writes one key per line; NaN when it is missing.
double jsonNumber(const std::string& json, const std::string& key)
{
  std::smatch match;
  if (!std::regex_search(json, match, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return std::nan("");
  return std::stod(match[1]);
}

class MapBagTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    char pattern[] = "/tmp/test_map_bag.XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
    for (const char* tool : {"simulate_bag", "map_bag", "render_map", "map_to_mesh", "calibrate_depth"})
      ASSERT_TRUE(fs::exists(toolPath(tool))) << toolPath(tool) << " is missing: build the tools first "
                                              << "(make simulate_bag map_bag render_map map_to_mesh calibrate_depth)";
  }

  void TearDown() override
  {
    // A failed test keeps its bags and outputs for a look.
    if (HasFailure())
      std::printf("outputs kept in %s\n", dir_.c_str());
    else
      fs::remove_all(dir_);
  }

  // Runs a tool; returns its exit status and prints its output when the status is unexpected.
  int run(const std::string& tool, const std::string& arguments, int expected = 0)
  {
    const std::string log = (dir_ / (tool + ".log")).string();
    const std::string command = toolPath(tool) + " " + arguments + " >" + log + " 2>&1";
    const int status = std::system(command.c_str());
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (code != expected)
      std::printf("$ %s\n%s(exit status %d)\n", command.c_str(), readFile(log).c_str(), code);
    else
      std::printf("$ %s\n%s", command.c_str(), readFile(log).c_str());
    return code;
  }

  fs::path dir_;
};

TEST_F(MapBagTest, MapsSimulatedLoopWithIcp)
{
  const fs::path bag = dir_ / "loop.bag", truth = dir_ / "groundtruth.txt", out = dir_ / "out";
  // The first 6 s of the loop (a fifth of it, past several keyframe changes):
  // the whole loop takes a few minutes under load, `make demo` maps it.
  ASSERT_EQ(run("simulate_bag", "--output " + bag.string() + " --duration 6 --rate 30 --groundtruth " +
                                    truth.string()),
            0);
  ASSERT_TRUE(fs::exists(bag));
  EXPECT_FALSE(fs::exists(bag.string() + ".tmp"));
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + out.string() + " --method icp"), 0);

  for (const char* name : {"map.pcd", "trajectory.txt", "stats.csv", "summary.json"})
  {
    EXPECT_TRUE(fs::exists(out / name)) << name;
    EXPECT_FALSE(fs::exists(out / (std::string(name) + ".tmp"))) << name;
  }

  const std::string summary = readFile(out / "summary.json");
  for (const char* key : {"frames", "tracked", "failures", "ms_per_frame_mean", "ms_per_frame_median",
                          "ms_per_frame_max", "map_points", "map_bytes", "fps"})
    EXPECT_FALSE(std::isnan(jsonNumber(summary, key))) << "summary.json lacks " << key << ":\n" << summary;
  EXPECT_NE(summary.find("\"method\": \"icp\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"stage_ms_median\": {"), std::string::npos) << summary;
  for (const char* stage : {"depth_to_cloud", "downsample", "features", "registration", "map"})
    EXPECT_FALSE(std::isnan(jsonNumber(summary, stage))) << "stage_ms_median lacks " << stage;

  const double frames = jsonNumber(summary, "frames");
  const double tracked = jsonNumber(summary, "tracked");
  EXPECT_EQ(frames, 180);
  EXPECT_EQ(jsonNumber(summary, "failures"), frames - tracked);
  EXPECT_EQ(tracked, frames);

  std::istringstream csv(readFile(out / "stats.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "stamp,time_ms,inliers,fitness,converged,map_points");
  int rows = 0;
  const std::regex row("[0-9.]+,[0-9.]+,[0-9]+,[0-9.]+,[01],[0-9]+");
  while (std::getline(csv, line))
  {
    EXPECT_TRUE(std::regex_match(line, row)) << "stats.csv row " << rows + 1 << ": " << line;
    ++rows;
  }
  EXPECT_EQ(rows, frames);

  pcl::PointCloud<Point> map;
  ASSERT_EQ(pcl::io::loadPCDFile((out / "map.pcd").string(), map), 0);
  EXPECT_GT(map.size(), 0u);
  EXPECT_EQ(static_cast<double>(map.size()), jsonNumber(summary, "map_points"));

  const Trajectory ground_truth = readTumTrajectory(truth.string());
  const Trajectory estimate = readTumTrajectory((out / "trajectory.txt").string());
  EXPECT_EQ(ground_truth.size(), 180u);
  EXPECT_EQ(static_cast<double>(estimate.size()), tracked);
  // The map frame is REP-105 map, the base's first pose: the first pose is the mount, by
  // default the camera as the base and its color optical frame.
  ASSERT_FALSE(estimate.empty());
  EXPECT_TRUE(estimate.front().pose.isApprox(cameraLinkToRgbOptical(), 1e-6)) << estimate.front().pose.matrix();
  const AteResult ate = computeAte(ground_truth, estimate);
  // Whole-microsecond stamps on both sides: every tracked frame matches its ground truth.
  EXPECT_EQ(ate.matches.size(), estimate.size());
  std::printf("ATE over %zu frames: rmse %.4f m, max %.4f m\n", ate.matches.size(), ate.rmse, ate.max);
  // The target; the whole loop measured 6.6 mm (README).
  EXPECT_LE(ate.rmse, 0.02);

  // z up: the room's vertical (world z) in the map frame is the map's z, but for the camera's
  // pitch at the start (the camera is the base). The world's pose of the map frame is the first
  // camera's through both trajectories.
  const Isometry T_world_map = ground_truth.front().pose * estimate.front().pose.inverse();
  const Eigen::Vector3d up = T_world_map.linear().transpose() * Eigen::Vector3d::UnitZ();
  std::printf("world up in the map frame: %.3f %.3f %.3f\n", up.x(), up.y(), up.z());
  EXPECT_GT(up.z(), std::cos(35.0 * M_PI / 180.0));
  EXPECT_LT(std::abs(up.y()), 0.05);

  // render_map's default view is from above (--up z): the image spans the map's x and y.
  const fs::path png = dir_ / "map.png";
  ASSERT_EQ(run("render_map", "--map " + (out / "map.pcd").string() + " --output " + png.string()), 0);
  const Image8 image = readPng8(png.string());
  Eigen::Vector3f low_corner = Eigen::Vector3f::Constant(1e9f), high_corner = -low_corner;
  for (const Point& point : map.points)
  {
    low_corner = low_corner.cwiseMin(point.getVector3fMap());
    high_corner = high_corner.cwiseMax(point.getVector3fMap());
  }
  const Eigen::Vector3f extent = high_corner - low_corner;
  // render_map leaves a 10-pixel border around the points.
  EXPECT_NEAR((image.width - 20.0) / (image.height - 20.0), extent.x() / extent.y(), 0.02 * extent.x() / extent.y())
      << image.width << "x" << image.height << " for a map of " << extent.transpose() << " m";

  // map_to_mesh meshes it in the same frame.
  const fs::path mesh = dir_ / "map.ply";
  ASSERT_EQ(run("map_to_mesh", "--map " + (out / "map.pcd").string() + " --output " + mesh.string()), 0);
  const std::string ply = readFile(mesh);
  std::smatch faces;
  ASSERT_TRUE(std::regex_search(ply, faces, std::regex("element face ([0-9]+)\n"))) << ply.substr(0, 300);
  EXPECT_GT(std::stod(faces[1]), 0.5 * map.size());
  EXPECT_FALSE(fs::exists(mesh.string() + ".tmp"));
  EXPECT_EQ(run("map_to_mesh", "--map " + (dir_ / "missing.pcd").string() + " --output " + mesh.string(), 1), 1);
  EXPECT_EQ(run("map_to_mesh", "--map " + (out / "map.pcd").string() + " --output " + mesh.string() + " --radius 0", 2),
            2);
}

// The mount comes from the bag's /tf_static when it has base_link -> the depth images' frame, else
// from --base-to-camera; it moves the map and the trajectory rigidly, so the ATE stays as it was.
TEST_F(MapBagTest, MountFromTheBagsTfStaticOrTheFlag)
{
  const fs::path bag = dir_ / "short.bag", truth = dir_ / "groundtruth.txt";
  ASSERT_EQ(run("simulate_bag", "--output " + bag.string() + " --duration 0.5 --rate 30 --groundtruth " + truth.string()),
            0);
  const auto firstPose = [](const fs::path& out) {
    const Trajectory trajectory = readTumTrajectory((out / "trajectory.txt").string());
    return trajectory.empty() ? Isometry(Eigen::Matrix4d::Zero()) : trajectory.front().pose;
  };

  const fs::path plain = dir_ / "plain", flag = dir_ / "flag", tf_static = dir_ / "tf_static";
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + plain.string() + " --method icp"), 0);
  EXPECT_TRUE(firstPose(plain).isApprox(cameraLinkToRgbOptical(), 1e-6));
  const std::string plain_summary = readFile(plain / "summary.json");
  EXPECT_NE(plain_summary.find("\"mount_source\": \"default --base-to-camera\""), std::string::npos) << plain_summary;

  // A camera 1.2 m up a robot, 0.1 m ahead of its centre, pitched 0.3 rad down, turned 0.2 rad left.
  const Isometry T_base_camera_link = fromXyzYpr(0.1, 0.0, 1.2, 0.2, 0.3, 0.0);
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + flag.string() +
                               " --method icp --base-to-camera \"0.1 0 1.2 0.2 0.3 0\""),
            0);
  EXPECT_TRUE(firstPose(flag).isApprox(T_base_camera_link * cameraLinkToRgbOptical(), 1e-6))
      << firstPose(flag).matrix();
  const std::string flag_summary = readFile(flag / "summary.json");
  EXPECT_NEAR(jsonNumber(flag_summary, "ate_rmse"), jsonNumber(plain_summary, "ate_rmse"), 1e-6);

  // The same robot's /tf_static in the bag, with an optical frame of its own placement.
  const Isometry T_link_optical = fromXyzYpr(0.01, -0.03, 0.02, -M_PI / 2, 0.0, -M_PI / 2);
  {
    rosbag::Bag output(bag.string(), rosbag::bagmode::Append);
    tf2_msgs::TFMessage message;
    geometry_msgs::TransformStamped mount = tf2::eigenToTransform(T_base_camera_link);
    mount.header.frame_id = "base_link";
    mount.child_frame_id = "camera_link";
    geometry_msgs::TransformStamped optical = tf2::eigenToTransform(T_link_optical);
    optical.header.frame_id = "camera_link";
    optical.child_frame_id = "camera_rgb_optical_frame";
    message.transforms = {mount, optical};
    output.write("/tf_static", ros::Time(1.0), message);
  }
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + tf_static.string() + " --method icp"), 0);
  EXPECT_TRUE(firstPose(tf_static).isApprox(T_base_camera_link * T_link_optical, 1e-6)) << firstPose(tf_static).matrix();
  const std::string tf_summary = readFile(tf_static / "summary.json");
  EXPECT_NE(tf_summary.find("\"mount_source\": \"bag /tf_static\""), std::string::npos) << tf_summary;
  EXPECT_NEAR(jsonNumber(tf_summary, "ate_rmse"), jsonNumber(plain_summary, "ate_rmse"), 1e-6);

  // A base on the floor under the camera, level, as the simulated camera starts (1.35 m up,
  // pitched down): the map is level with the floor at z = 0, its lowest points.
  const Isometry first_camera = readTumTrajectory(truth.string()).front().pose;
  const Eigen::Vector3d forward = first_camera.linear().col(2);
  const double height = first_camera.translation().z(), pitch = std::asin(-forward.z());
  const fs::path level = dir_ / "level";
  char mount_text[96];
  std::snprintf(mount_text, sizeof(mount_text), "\"0 0.045 %.6f 0 %.6f 0\"", height, pitch);
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + level.string() + " --method icp --base-to-camera " +
                               mount_text),
            0);
  pcl::PointCloud<Point> map;
  ASSERT_EQ(pcl::io::loadPCDFile((level / "map.pcd").string(), map), 0);
  ASSERT_GT(map.size(), 1000u);
  std::vector<float> heights;
  for (const Point& point : map.points) heights.push_back(point.z);
  std::sort(heights.begin(), heights.end());
  const float lowest = heights[heights.size() / 200];
  size_t floor_points = 0;
  for (const float z : heights) floor_points += std::abs(z) < 0.03f;
  std::printf("level mount (%.3f m up, pitch %.3f rad): lowest 0.5 %% of the map at z = %.3f m, %zu of %zu points "
              "within 3 cm of z = 0\n",
              height, pitch, lowest, floor_points, map.size());
  EXPECT_NEAR(lowest, 0.0, 0.03);
  EXPECT_GT(floor_points, map.size() / 200);

  EXPECT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + flag.string() + " --base-to-camera \"1 2 3\"", 2),
            2);
}

// The whole loop at every 5th frame (180 frames, about a minute under load): the camera comes back
// to where it started, loop closure closes it and the corrected trajectory is nearer the ground
// truth than the odometry (measured 7.4 -> 2.4 mm). --no-loop-closure maps with the odometry alone.
TEST_F(MapBagTest, LoopClosureLowersTheAteAndCanBeTurnedOff)
{
  const fs::path bag = dir_ / "loop.bag", on = dir_ / "on", off = dir_ / "off";
  ASSERT_EQ(run("simulate_bag", "--output " + bag.string() + " --every 5"), 0);
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + on.string()), 0);
  const std::string with = readFile(on / "summary.json");
  EXPECT_NE(with.find("\"loop_closure\": true"), std::string::npos) << with;
  EXPECT_GE(jsonNumber(with, "loops_closed"), 1) << with;
  EXPECT_GE(jsonNumber(with, "loop_checks"), jsonNumber(with, "loops_closed"));
  EXPECT_GT(jsonNumber(with, "loop_check_ms_mean"), 0.0);
  EXPECT_GE(jsonNumber(with, "map_rebuilds"), 1);
  // The ground truth comes from the bag's /tf.
  const double ate = jsonNumber(with, "ate_rmse"), odometry_ate = jsonNumber(with, "ate_odometry_rmse");
  ASSERT_FALSE(std::isnan(ate)) << with;
  ASSERT_FALSE(std::isnan(odometry_ate)) << with;
  EXPECT_EQ(jsonNumber(with, "ate_matches"), 180);
  std::printf("ATE with loop closure %.4f m, odometry alone %.4f m\n", ate, odometry_ate);
  EXPECT_LT(ate, 0.8 * odometry_ate);
  // The trajectory written is the corrected one.
  const Trajectory written = readTumTrajectory((on / "trajectory.txt").string());
  const Trajectory truth = [&] {
    Trajectory poses;
    rosbag::Bag input(bag.string());
    for (const rosbag::MessageInstance& message : rosbag::View(input, rosbag::TopicQuery("/tf")))
    {
      const tf2_msgs::TFMessageConstPtr tf = message.instantiate<tf2_msgs::TFMessage>();
      for (const geometry_msgs::TransformStamped& transform : tf->transforms)
        poses.push_back({transform.header.stamp.toSec(), tf2::transformToEigen(transform)});
    }
    return poses;
  }();
  EXPECT_NEAR(computeAte(truth, written).rmse, ate, 1e-5);

  // Off: a short stretch is enough to see the flag taken.
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + off.string() + " --duration 2 --no-loop-closure"),
            0);
  const std::string without = readFile(off / "summary.json");
  EXPECT_NE(without.find("\"loop_closure\": false"), std::string::npos) << without;
  EXPECT_EQ(jsonNumber(without, "loops_closed"), 0);
  EXPECT_EQ(jsonNumber(without, "loop_checks"), 0);
  // Without corrections the two ATEs are of the same trajectory.
  EXPECT_DOUBLE_EQ(jsonNumber(without, "ate_rmse"), jsonNumber(without, "ate_odometry_rmse"));
}

TEST_F(MapBagTest, ReadsMetresDepthWithConfigAndTimeRange)
{
  const fs::path bag = dir_ / "metres.bag", out = dir_ / "out";
  ASSERT_EQ(run("simulate_bag", "--output " + bag.string() + " --duration 0.5 --no-noise --depth-encoding 32FC1"), 0);
  const std::string config = ros::package::getPath("kinect_mapping") + "/config/mapping.yaml";
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + out.string() + " --config " + config +
                               " --start 0.1 --duration 0.2"),
            0);
  const std::string summary = readFile(out / "summary.json");
  EXPECT_NE(summary.find("\"depth_topic\": \"/camera/depth/image\""), std::string::npos) << summary;
  const double frames = jsonNumber(summary, "frames");
  // 0.2 s of a 30 Hz bag; whether the frames on the range's ends count is rosbag's business.
  EXPECT_GE(frames, 5);
  EXPECT_LE(frames, 8);
  EXPECT_EQ(jsonNumber(summary, "tracked"), frames);
}

// --kinect sets one effect of the kinect model and says so; --no-shake takes the basic model's path,
// whose ground truth differs from the shaking kinect path's.
TEST_F(MapBagTest, SimulateBagSetsKinectEffectsAndTheShake)
{
  const auto path = [this](const std::string& name) { return (dir_ / name).string(); };
  EXPECT_EQ(run("simulate_bag", "--output " + path("a.bag") + " --kinect bias=0", 2), 2);
  EXPECT_EQ(run("simulate_bag", "--output " + path("a.bag") + " --kinect depth_bias=-1", 2), 2);
  EXPECT_EQ(run("simulate_bag", "--output " + path("a.bag") + " --kinect depth_bias", 2), 2);
  EXPECT_FALSE(fs::exists(path("a.bag")));

  const std::string short_run = " --duration 0.2 --rate 30 --groundtruth ";
  ASSERT_EQ(run("simulate_bag", "--output " + path("k.bag") + short_run + path("k.txt") +
                                    " --kinect depth_bias=0 --kinect readout_time=0"),
            0);
  EXPECT_NE(readFile(dir_ / "simulate_bag.log").find("noise model kinect with depth_bias=0 readout_time=0"),
            std::string::npos);
  ASSERT_EQ(run("simulate_bag", "--output " + path("still.bag") + short_run + path("still.txt") + " --no-shake"), 0);
  ASSERT_EQ(run("simulate_bag", "--output " + path("b.bag") + short_run + path("b.txt") + " --noise-model basic"), 0);
  EXPECT_EQ(readFile(dir_ / "still.txt"), readFile(dir_ / "b.txt"));
  EXPECT_NE(readFile(dir_ / "still.txt"), readFile(dir_ / "k.txt"));
}

// simulate_bag --path wall renders the views calibrate_depth learns the camera's depth correction
// from; map_bag reads it through its --config and says so, and a file that is not one is an error.
TEST_F(MapBagTest, CalibrateDepthLearnsACorrectionThatMapBagApplies)
{
  const auto path = [this](const std::string& name) { return (dir_ / name).string(); };
  ASSERT_EQ(run("simulate_bag", "--output " + path("wall.bag") + " --path wall --rate 2"), 0);
  EXPECT_NE(readFile(dir_ / "simulate_bag.log").find("80 frames 640x480 at 2 Hz (every 1), 40.000 s of the wall path"),
            std::string::npos);
  ASSERT_EQ(run("calibrate_depth", "--bag " + path("wall.bag") + " --output " + path("correction.yaml")), 0);
  const std::string report = readFile(dir_ / "calibrate_depth.log");
  EXPECT_NE(report.find("80 of 80 frames of /camera/depth/image_raw used (0 left out), 32x24 cells over 640x480"),
            std::string::npos);
  const std::string correction = readFile(dir_ / "correction.yaml");
  EXPECT_NE(correction.find("model: inverse_depth_offset"), std::string::npos) << correction;

  ASSERT_EQ(run("simulate_bag", "--output " + path("loop.bag") + " --duration 0.3"), 0);
  std::ofstream(path("corrected.yaml")) << "depth_to_cloud:\n  depth_correction: " << path("correction.yaml") << "\n";
  ASSERT_EQ(run("map_bag", "--bag " + path("loop.bag") + " --output " + path("out") + " --config " + path("corrected.yaml")), 0);
  const std::string summary = readFile(dir_ / "out" / "summary.json");
  EXPECT_NE(summary.find("\"depth_correction\": \"" + path("correction.yaml") + "\""), std::string::npos) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracked"), jsonNumber(summary, "frames"));

  // Not a correction: a bag, a missing file, a room instead of a wall.
  std::ofstream(path("wrong.yaml")) << "depth_to_cloud:\n  depth_correction: " << path("loop.bag") << "\n";
  EXPECT_EQ(run("map_bag", "--bag " + path("loop.bag") + " --output " + path("out2") + " --config " + path("wrong.yaml"), 1), 1);
  EXPECT_NE(readFile(dir_ / "map_bag.log").find("parameter depth_correction: depth correction " + path("loop.bag") +
                                                " is not an OpenCV FileStorage file"),
            std::string::npos);
  EXPECT_EQ(run("calibrate_depth", "--bag " + path("missing.bag") + " --output " + path("c.yaml"), 1), 1);
  EXPECT_EQ(run("calibrate_depth", "--bag " + path("loop.bag") + " --output " + path("c.yaml"), 1), 1);
  EXPECT_NE(readFile(dir_ / "calibrate_depth.log").find("wall views used"), std::string::npos);
  EXPECT_FALSE(fs::exists(path("c.yaml")));
  EXPECT_EQ(run("calibrate_depth", "--bag " + path("wall.bag"), 2), 2);
}

TEST_F(MapBagTest, BadInputFails)
{
  const std::string out = " --output " + (dir_ / "out").string();
  EXPECT_EQ(run("map_bag", "--bag " + (dir_ / "missing.bag").string() + out, 1), 1);

  const std::string empty = (dir_ / "empty.bag").string();
  {
    rosbag::Bag bag(empty, rosbag::bagmode::Write);
  }
  EXPECT_EQ(run("map_bag", "--bag " + empty + out, 1), 1);

  const std::string no_depth = (dir_ / "no_depth.bag").string();
  {
    rosbag::Bag bag(no_depth, rosbag::bagmode::Write);
    bag.write("/tf", ros::Time(1.0), tf2_msgs::TFMessage());
  }
  EXPECT_EQ(run("map_bag", "--bag " + no_depth + out, 1), 1);

  EXPECT_EQ(run("map_bag", "--bag " + empty + out + " --method ndt", 2), 2);
  EXPECT_EQ(run("map_bag", "--output x", 2), 2);
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "bad input must not leave an output directory behind";
}
}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
