#pragma once
// tum_to_bag's command line.
#include <limits>
#include <string>

namespace kinect_mapping
{
namespace tum_to_bag
{
struct Options
{
  std::string dataset;
  std::string output;
  std::string camera_file;
  std::string depth_encoding = "32FC1";
  std::string depth_topic;
  std::string groundtruth;
  bool no_groundtruth = false;
  double max_difference = 0.02;
  long max_frames = -1;
  std::string compression = "none";
  bool force = false;
  std::string layout;  // empty: found from the files
  double rate = std::numeric_limits<double>::quiet_NaN();
  // Set from the command line; NaN = not given.
  double depth_scale = std::numeric_limits<double>::quiet_NaN();
  double fx = std::numeric_limits<double>::quiet_NaN();
  double fy = std::numeric_limits<double>::quiet_NaN();
  double cx = std::numeric_limits<double>::quiet_NaN();
  double cy = std::numeric_limits<double>::quiet_NaN();
};

/// The flags of argv; throws UsageError on a bad command line (--help exits).
Options parseOptions(int argc, char** argv);
}  // namespace tum_to_bag
}  // namespace kinect_mapping
