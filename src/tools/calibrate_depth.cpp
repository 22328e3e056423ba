// Learns a depth camera's fixed depth distortion from a bag of views of a flat wall and writes
// the correction that depth_to_cloud/depth_correction (and map_bag's --config) applies.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <kinect_mapping/depth_correction.h>
#include <kinect_mapping/ros/image_conversions.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: calibrate_depth --bag WALL.bag --output CORRECTION.yaml [options]\n"
    "\n"
    "Learns the depth camera's fixed depth distortion (an uncalibrated Kinect v1 reads a flat wall as\n"
    "a shallow bowl, a few mm at 2 m) from depth images of a bare flat wall filling the view, seen\n"
    "from 0.5 to 4 m and at several angles: move the camera slowly towards and away from the wall,\n"
    "turning it so that every part of the image sees the wall near and far. Each frame's wall is\n"
    "fitted as a plane; the residual, averaged per grid cell, is the correction, an inverse-depth\n"
    "offset without an affine part (a flat wall cannot observe one). Frames that are not a wall\n"
    "view (a plane explains less than 80 %% of them) are left out. Use the written file as\n"
    "depth_to_cloud/depth_correction (mapping.launch, map_bag --config).\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Prints the frames used and left out, the correction's size and the wall planes' residual.\n"
    "Exit status: 0 success, 1 failure (bag, topics, too few wall views), 2 bad command line.\n";

struct Options
{
  std::string bag;
  std::string output;
  std::string depth_topic;
  std::string info_topic = "/camera/depth/camera_info";
  long grid_columns = 32;
  long grid_rows = 24;
  double min_depth = 0.5;
  double max_depth = 4.0;
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(kUsage,
              {Flag::text("--bag", "WALL.bag", "bag of depth images of a flat wall (required)", &options.bag),
               Flag::text("--output", "FILE.yaml", "correction to write (required; OpenCV FileStorage YAML)",
                          &options.output),
               Flag::text("--depth-topic", "T",
                          "sensor_msgs/Image depth, 16UC1 mm or 32FC1 m (default: /camera/depth/image_raw,\n"
                          "else /camera/depth/image)",
                          &options.depth_topic),
               Flag::text("--depth-info-topic", "T", "default /camera/depth/camera_info", &options.info_topic),
               Flag::integer("--grid-columns", "N", "cells across the image (default 32)", &options.grid_columns, 2),
               Flag::integer("--grid-rows", "N", "cells down the image (default 24)", &options.grid_rows, 2),
               Flag::number("--min-depth", "M", "nearest reading used, m (default 0.5)", &options.min_depth),
               Flag::number("--max-depth", "M", "farthest reading used, m (default 4.0)", &options.max_depth)},
              kEpilogue, 22)
      .parse(argc, argv);
  if (options.bag.empty()) throw UsageError("--bag WALL.bag is required");
  if (options.output.empty()) throw UsageError("--output FILE.yaml is required");
  if (!(options.min_depth > 0.0 && options.min_depth < options.max_depth))
    throw UsageError("--min-depth must be positive and below --max-depth");
  return options;
}

bool hasTopic(rosbag::Bag& bag, const std::string& topic)
{
  return rosbag::View(bag, rosbag::TopicQuery(topic)).size() > 0;
}

}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("calibrate_depth", argc, argv, parseOptions, &options)) return 2;
  try
  {
    rosbag::Bag bag(options.bag, rosbag::bagmode::Read);
    std::string depth_topic = options.depth_topic;
    if (depth_topic.empty())
      depth_topic = hasTopic(bag, "/camera/depth/image_raw") ? "/camera/depth/image_raw" : "/camera/depth/image";
    if (!hasTopic(bag, depth_topic)) throw std::runtime_error(options.bag + ": no depth image on " + depth_topic);
    sensor_msgs::CameraInfoConstPtr info;
    for (const rosbag::MessageInstance& message : rosbag::View(bag, rosbag::TopicQuery(options.info_topic)))
      if ((info = message.instantiate<sensor_msgs::CameraInfo>())) break;
    if (!info) throw std::runtime_error(options.bag + ": no camera_info on " + options.info_topic);
    const CameraIntrinsics intrinsics = toIntrinsics(*info);

    DepthCalibrationSettings settings;
    settings.grid_columns = static_cast<int>(options.grid_columns);
    settings.grid_rows = static_cast<int>(options.grid_rows);
    settings.min_depth = options.min_depth;
    settings.max_depth = options.max_depth;
    DepthCalibration calibration(settings);
    size_t frames = 0, left_out = 0;
    double squares = 0.0;
    std::string last_reason;
    for (const rosbag::MessageInstance& message : rosbag::View(bag, rosbag::TopicQuery(depth_topic)))
    {
      const sensor_msgs::ImageConstPtr image = message.instantiate<sensor_msgs::Image>();
      if (!image) continue;
      ++frames;
      DepthImageView view;
      ImageStorage storage;
      const std::string problem = toDepthImageView(*image, &view, &storage);
      const DepthCalibrationFrame frame =
          problem.empty() ? calibration.addFrame(view, intrinsics) : DepthCalibrationFrame{};
      if (!frame.used)
      {
        ++left_out;
        last_reason = problem.empty() ? frame.reason : problem;
        continue;
      }
      squares += frame.rms_residual * frame.rms_residual;
    }
    DepthCorrection correction;
    std::string error;
    if (!calibration.result(&correction, &error))
      throw std::runtime_error(error + (last_reason.empty() ? "" : " (last frame left out: " + last_reason + ")"));

    double offset_squares = 0.0, largest = 0.0;
    for (const float offset : correction.inverse_depth_offset)
    {
      offset_squares += double(offset) * offset;
      largest = std::max(largest, std::abs(double(offset)));
    }
    const double offset_rms = std::sqrt(offset_squares / correction.inverse_depth_offset.size());

    if (!writeDepthCorrection(options.output, correction, &error)) throw std::runtime_error(error);
    const size_t used = calibration.framesUsed();
    std::printf("calibrate_depth: %zu of %zu frames of %s used (%zu left out%s%s), %dx%d cells over %dx%d\n", used,
                frames, depth_topic.c_str(), left_out, last_reason.empty() ? "" : "; the last: ", last_reason.c_str(),
                correction.grid_columns, correction.grid_rows, correction.image_width, correction.image_height);
    // An inverse-depth offset e moves a reading at depth z by about e z^2.
    std::printf("correction: RMS %.3g 1/m (%.2f mm at 2 m), largest %.3g 1/m (%.2f mm at 2 m); the wall planes' "
                "RMS residual %.3g 1/m (the noise it is averaged from)\n",
                offset_rms, 4000.0 * offset_rms, largest, 4000.0 * largest,
                std::sqrt(squares / std::max<size_t>(used, 1)));
    std::printf("wrote %s\n", options.output.c_str());
    return 0;
  }
  catch (const std::exception& e)
  {
    std::fprintf(stderr, "calibrate_depth: %s\n", e.what());
    return 1;
  }
}
