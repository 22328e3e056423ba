#pragma once
// The real RGB-D frames of ../shared/data laid out as TUM RGB-D datasets (rgb.txt, depth.txt,
// groundtruth.txt, rgb/, depth/), for the tests of tum_to_bag, map_bag and replay.launch.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <kinect_mapping/trajectory.h>

#include "../core/test_data.h"

namespace kinect_mapping
{
namespace test
{
namespace fs = std::filesystem;

// slambook2's ch5 RGB-D frames: 16-bit PGM depth in millimetres, approximate poses.
constexpr int kCh5Frames = 5;
// Made-up stamps: the frames are far apart in motion, so their spacing matters only to replay,
// whose chain must finish a frame before the next arrives.
constexpr double kCh5FirstStamp = 1000.0;
constexpr double kCh5Period = 1.0;
// Depth is listed 5 ms after color, as the Kinect's two streams are: tum_to_bag must pair them.
constexpr double kCh5DepthDelay = 0.005;
const char* const kCh5ConvertArguments = "--depth-scale 1000 --fx 518 --fy 519 --cx 325.5 --cy 253.5";

inline double ch5Stamp(int frame)
{
  return kCh5FirstStamp + frame * kCh5Period;
}

/// pose.txt (`tx ty tz qx qy qz qw` camera-to-world per frame) at the depth images' stamps.
inline Trajectory ch5Poses()
{
  const std::string path = dataPath("slambook2/ch5_rgbd/pose.txt");
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  Trajectory poses;
  double t[3], q[4];
  while (in >> t[0] >> t[1] >> t[2] >> q[0] >> q[1] >> q[2] >> q[3])
  {
    StampedPose pose;
    pose.timestamp = ch5Stamp(static_cast<int>(poses.size())) + kCh5DepthDelay;
    pose.pose.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
    pose.pose.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    poses.push_back(pose);
  }
  if (poses.size() != kCh5Frames) throw std::runtime_error(path + ": expected 5 poses");
  return poses;
}

inline void writeText(const fs::path& path, const std::string& text)
{
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

inline std::string readText(const fs::path& path)
{
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Copies the ch5 frames into `dir` as a TUM dataset: rgb/N.png, depth/N.pgm, the lists and
/// groundtruth.txt from pose.txt.
inline void writeCh5Dataset(const fs::path& dir)
{
  const fs::path source = dataPath("slambook2/ch5_rgbd");
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  std::string rgb = "# color images\n# timestamp filename\n", depth = "# depth maps\n# timestamp filename\n";
  char line[128];
  for (int k = 0; k < kCh5Frames; ++k)
  {
    const std::string n = std::to_string(k + 1);
    fs::copy_file(source / "color" / (n + ".png"), dir / "rgb" / (n + ".png"), fs::copy_options::overwrite_existing);
    fs::copy_file(source / "depth" / (n + ".pgm"), dir / "depth" / (n + ".pgm"),
                  fs::copy_options::overwrite_existing);
    std::snprintf(line, sizeof(line), "%.6f rgb/%s.png\n", ch5Stamp(k), n.c_str());
    rgb += line;
    std::snprintf(line, sizeof(line), "%.6f depth/%s.pgm\n", ch5Stamp(k) + kCh5DepthDelay, n.c_str());
    depth += line;
  }
  writeText(dir / "rgb.txt", rgb);
  writeText(dir / "depth.txt", depth);
  std::string truth = "# ground truth trajectory (slambook2 pose.txt)\n# timestamp tx ty tz qx qy qz qw\n";
  for (const StampedPose& pose : ch5Poses())
  {
    const Eigen::Quaterniond q(pose.pose.rotation());
    const Eigen::Vector3d t = pose.pose.translation();
    std::snprintf(line, sizeof(line), "%.6f %.6f %.6f %.6f %.7f %.7f %.7f %.7f\n", pose.timestamp, t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    truth += line;
  }
  writeText(dir / "groundtruth.txt", truth);
}

/// One TUM frame from Open3D's test data (depth factor 5000), as a one-frame TUM dataset.
inline void writeTumSingleDataset(const fs::path& dir)
{
  const fs::path source = dataPath("tum_single");
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  fs::copy_file(source / "TUM_color.png", dir / "rgb" / "1305031102.175304.png", fs::copy_options::overwrite_existing);
  fs::copy_file(source / "TUM_depth.png", dir / "depth" / "1305031102.160407.png", fs::copy_options::overwrite_existing);
  writeText(dir / "rgb.txt", "# color images\n1305031102.175304 rgb/1305031102.175304.png\n");
  writeText(dir / "depth.txt", "# depth maps\n1305031102.160407 depth/1305031102.160407.png\n");
}

/// A tool built beside the running test binary (the package's devel lib directory).
inline std::string toolPath(const std::string& name)
{
  return (fs::read_symlink("/proc/self/exe").parent_path() / name).string();
}

/// Runs a shell command with stdout and stderr into `log`; returns the exit status (128 + signal
/// when killed).
inline int runCommand(const std::string& command, const fs::path& log)
{
  const int status = std::system((command + " >" + log.string() + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}
}  // namespace test
}  // namespace kinect_mapping
