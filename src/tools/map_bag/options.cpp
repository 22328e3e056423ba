#include "options.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <kinect_mapping/pipeline.h>

#include "../command_line.h"

namespace kinect_mapping
{
namespace map_bag
{
namespace
{
const char* const kUsage =
    "Usage: map_bag --bag IN.bag --output DIR [options]\n"
    "\n"
    "Runs the mapping pipeline of the nodelets over a bag as fast as possible and writes\n"
    "  DIR/map.pcd         voxel map (binary PCD, PointXYZRGB in the map frame; white without color)\n"
    "  DIR/trajectory.txt  TUM trajectory: depth stamp and camera (optical frame) pose in the map\n"
    "                      frame of every tracked frame, corrected by loop closure; one segment\n"
    "  DIR/trajectory_segments/NN.txt  the other segments (after a loss of tracking that no loop\n"
    "                      closure placed, or a second pass after time went back), one file each\n"
    "  DIR/stats.csv       stamp,time_ms,inliers,fitness,converged,map_points per frame\n"
    "  DIR/summary.json    frames, tracked, failures, fps, ms/frame and per-stage medians, map size,\n"
    "                      loops closed, ATE against the ground truth when there is one\n"
    "Frames as the live chain's ~save_map and ~save_trajectory write them: the map frame is REP-105\n"
    "`map` (z up), the base's pose at the first frame; poses are of the depth images' optical frame\n"
    "(z forward, x right, y down), so the first pose is the camera mount base_link -> optical frame:\n"
    "the bag's /tf_static when it has that chain, else --base-to-camera with camera_link -> optical\n"
    "frame as camera_frames.launch.xml publishes it.\n"
    "\n"
    "Options:\n";

const char* const kEpilogue =
    "\n"
    "Ctrl-C stops after the current frame and still writes the results so far (exit status 130).\n"
    "Exit status: 0 success, 1 bad input (bag, topics, config), 2 bad command line, 3 fewer than half\n"
    "of the frames tracked (the outputs are written all the same; stderr says what may help),\n"
    "130 interrupted.\n";
}  // namespace

Options parseOptions(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--bag", "IN.bag", "bag to read (required)", &options.bag),
       Flag::text("--output", "DIR", "output directory, created if missing (required)", &options.output),
       Flag::text("--method", "M", "icp | fbr | fbr_icp (default: odometry/method of the config)",
                  &options.method),
       Flag::text("--config", "FILE.yaml", "parameters, the sections of config/mapping.yaml (default: its values)",
                  &options.config),
       Flag::number("--start", "S", "skip the first S seconds of the bag (default 0)", &options.start),
       Flag::number("--duration", "D", "map only D seconds from the start (default: to the end)", &options.duration),
       Flag::text("--depth-topic", "T",
                  "depth image, sensor_msgs/Image or image_transport's compressedDepth\n"
                  "(default: the first the bag has of /camera/depth/image_raw,\n"
                  "/camera/depth/image, and the two with /compressedDepth)",
                  &options.depth_topic),
       Flag::text("--depth-info-topic", "T", "default /camera/depth/camera_info", &options.depth_info_topic),
       Flag::toggle("--use-color",
                    "color the map from the color images (default: white points, or\n"
                    "depth_to_cloud/use_color of the config)",
                    &options.use_color),
       Flag::custom("--rgb-topic", "T",
                    "color image, used with --use-color (default /camera/rgb/image_color;\n"
                    "T/compressed when the bag has only that, JPEG or PNG; by default\n"
                    "/camera/rgb/image_raw/compressed too)",
                    [&](const char* value) {
                      options.rgb_topic = value;
                      options.rgb_topic_given = true;
                    }),
       Flag::text("--rgb-info-topic", "T", "default /camera/rgb/camera_info", &options.rgb_info_topic),
       Flag::toggle("--no-loop-closure", "map with the odometry alone (loop_closure/enabled: false)",
                    &options.no_loop_closure),
       Flag::custom("--base-to-camera", "\"X Y Z YAW PITCH ROLL\"",
                    "camera_link in base_link (m, rad; as mapping.launch's base_to_camera),\n"
                    "used when the bag's /tf_static has no base_link -> optical frame\n"
                    "(default \"0 0 0 0 0 0\": the camera is the base); given, it wins",
                    [&](const char* value) {
                      const std::string text = value;
                      std::istringstream in(text);
                      std::vector<double> numbers;
                      double number;
                      while (in >> number) numbers.push_back(number);
                      if (!in.eof() || numbers.size() != 6 ||
                          !std::all_of(numbers.begin(), numbers.end(), [](double v) { return std::isfinite(v); }))
                        throw UsageError("--base-to-camera expects \"x y z yaw pitch roll\" (6 numbers), got '" +
                                         text + "'");
                      options.base_to_camera = numbers;
                      options.base_to_camera_given = true;
                    }),
       Flag::text("--groundtruth", "FILE",
                  "TUM trajectory to compute the ATE against (default: the bag's /tf\n"
                  "world -> camera_groundtruth, as simulate_bag and tum_to_bag write it)",
                  &options.groundtruth)},
      kEpilogue);
  command_line.parse(argc, argv);
  if (options.bag.empty()) throw UsageError("--bag IN.bag is required");
  if (options.output.empty()) throw UsageError("--output DIR is required");
  RegistrationMethod method;
  if (!options.method.empty() && !parseRegistrationMethod(options.method, &method))
    throw UsageError("--method must be icp, fbr or fbr_icp, got '" + options.method + "'");
  if (options.start < 0.0) throw UsageError("--start must not be negative");
  if (options.duration != -1.0 && !(options.duration > 0.0)) throw UsageError("--duration must be positive");
  return options;
}
}  // namespace map_bag
}  // namespace kinect_mapping
