// Converts an RGB-D dataset into a rosbag with the topics of the TUM benchmark bags and
// openni2_launch, so the mapping pipeline can replay it.
//
// Layouts read:
//   tum     DIR/rgb.txt and DIR/depth.txt ("timestamp filename" lines, '#' comments, file names
//           relative to DIR), optional DIR/groundtruth.txt ("timestamp tx ty tz qx qy qz qw").
//   frames  7-Scenes / 3DMatch: DIR/frame-NNNNNN.color.{png,jpg}, frame-NNNNNN.depth.png (mm),
//           optional frame-NNNNNN.pose.txt (4x4 camera-to-world) and camera-intrinsics.txt (3x3 K,
//           in DIR or its parent); no stamps, frame N is at N / --rate.
// Images are read by OpenCV: color in any format it decodes (PNG, JPEG, TIFF, ...), depth as
// 16-bit PNG, TIFF or PGM; raw depth values 0 and 65535 mean "no reading". Stamps below 1 s
// (rosbag cannot store 0, and ROS reads time 0 as "latest") are shifted by whole seconds.
//
// Bag written (each depth image is paired with the color image closest in time, within
// --max-difference; both messages of a pair carry the depth image's stamp so that exact-time
// synchronizers pair them):
//   /camera/depth/image        sensor_msgs/Image 32FC1, metres, NaN = no reading (as TUM bags)
//     or /camera/depth/image_raw  16UC1, millimetres, 0 = no reading (--depth-encoding 16UC1)
//   /camera/rgb/image_color    sensor_msgs/Image rgb8
//   /camera/rgb/camera_info, /camera/depth/camera_info   identical: depth is registered to color;
//                              recorded 1 us before their images, so players deliver them first
//   /tf                        tf2_msgs/TFMessage, ground truth `world` -> `camera_groundtruth`
// All images use frame_id `camera_rgb_optical_frame` (z forward, x right, y down).
// Frames: the ground truth goes to its own child frame `camera_groundtruth` (same optical-frame
// convention as TUM's groundtruth.txt) rather than to `camera_rgb_optical_frame`, so a mapping node
// that publishes its estimate as world -> camera_rgb_optical_frame does not conflict with it and
// rviz can show both. The bag is written to OUT.bag.tmp and renamed to OUT.bag only on success.
// Depth scale: a wrong one converts without a complaint and maps a scene scaled by the ratio, so
// the median depth of the first frames is checked before anything is written (checkDepthScale).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "command_line.h"
#include "tum_to_bag/conversion.h"
#include "tum_to_bag/dataset.h"
#include "tum_to_bag/options.h"

using namespace kinect_mapping;
using namespace kinect_mapping::tum_to_bag;

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("tum_to_bag", argc, argv, parseOptions, &options)) return 2;
  std::string layout = options.layout;
  try
  {
    if (layout.empty())
      layout = detectLayout(options.dataset);
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "tum_to_bag: %s\n", error.what());
    return 1;
  }
  const char* misplaced = nullptr;
  if (layout == "tum" && !std::isnan(options.rate))
    misplaced = "--rate applies to the frames layout: TUM lists carry their stamps";
  if (layout == "frames" && !options.groundtruth.empty())
    misplaced = "--groundtruth applies to the tum layout: the frames layout's ground truth is its frame-NNNNNN.pose.txt";
  if (misplaced)
  {
    std::fprintf(stderr, "tum_to_bag: %s (see --help)\n", misplaced);
    return 2;
  }
  const std::string temporary = options.output + ".tmp";
  installInterruptHandler();
  try
  {
    const Summary summary = convert(options, layout, temporary);
    if (std::rename(temporary.c_str(), options.output.c_str()) != 0)
      throw std::runtime_error(options.output + ": cannot rename " + temporary + ": " + std::strerror(errno));
    std::printf("%s: %zu frames %dx%d (of %zu depth, %zu color images), %zu ground-truth poses, depth %s on %s\n",
                options.output.c_str(), summary.frames, summary.width, summary.height, summary.depth_entries,
                summary.rgb_entries, summary.groundtruth_poses, options.depth_encoding.c_str(),
                options.depth_topic.c_str());
  }
  catch (const Interrupted&)
  {
    std::remove(temporary.c_str());
    std::fprintf(stderr, "tum_to_bag: interrupted: %s not written\n", options.output.c_str());
    return 130;
  }
  catch (const std::exception& error)
  {
    std::remove(temporary.c_str());
    std::fprintf(stderr, "tum_to_bag: %s\n", error.what());
    return 1;
  }
  return 0;
}
