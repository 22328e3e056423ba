#pragma once
// map_bag's command line.
#include <string>
#include <vector>

namespace kinect_mapping
{
namespace map_bag
{
struct Options
{
  std::string bag;
  std::string output;
  std::string method;
  std::string config;
  double start = 0.0;
  double duration = -1.0;  // < 0: to the end
  std::string depth_topic;  // empty: auto-detected
  std::string depth_info_topic = "/camera/depth/camera_info";
  std::string rgb_topic = "/camera/rgb/image_color";
  bool rgb_topic_given = false;
  std::string rgb_info_topic = "/camera/rgb/camera_info";
  bool no_loop_closure = false;
  bool use_color = false;
  std::string groundtruth;  // empty: from the bag's /tf, if any
  bool base_to_camera_given = false;
  std::vector<double> base_to_camera = {0, 0, 0, 0, 0, 0};  // x y z yaw pitch roll
};

/// The flags of argv; throws UsageError on a bad command line (--help exits).
Options parseOptions(int argc, char** argv);
}  // namespace map_bag
}  // namespace kinect_mapping
