#include "options.h"

#include <cmath>

#include "../command_line.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
namespace
{
const char* const kUsage =
    "Usage: tum_to_bag --dataset DIR --output OUT.bag [options]\n"
    "\n"
    "Reads an RGB-D dataset in one of two layouts (--layout; found from the files when not given):\n"
    "  tum     DIR/rgb.txt and DIR/depth.txt ('timestamp filename' per line, '#' comments,\n"
    "          timestamps increasing, names relative to DIR) and, when present,\n"
    "          DIR/groundtruth.txt (TUM trajectory)\n"
    "  frames  7-Scenes / 3DMatch: DIR/frame-NNNNNN.color.png or .color.jpg,\n"
    "          frame-NNNNNN.depth.png (16-bit millimetres, 65535 = no reading), when present\n"
    "          frame-NNNNNN.pose.txt (4x4 camera-to-world, the ground truth) and\n"
    "          camera-intrinsics.txt (3x3 K, in DIR or its parent; else --fx.. or 7-Scenes'\n"
    "          585 585 320 240); no stamps: frame N at 1 s + N / --rate\n"
    "Color in any format OpenCV reads (PNG, JPEG, TIFF, PGM/PPM, BMP), depth as 16-bit PNG, TIFF\n"
    "or PGM. Stamps below 1 s are shifted by whole seconds (said on stderr). Writes a rosbag with\n"
    "  /camera/depth/image (32FC1 m)  or  /camera/depth/image_raw (16UC1 mm, --depth-encoding 16UC1)\n"
    "  /camera/rgb/image_color (rgb8), /camera/rgb/camera_info, /camera/depth/camera_info\n"
    "  /tf: ground truth as world -> camera_groundtruth\n"
    "all images in frame camera_rgb_optical_frame (depth registered to color, as in TUM).\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Depth scale check: the median valid depth of the first 5 depth images must lie within a depth\n"
    "camera's 0.3-10 m; with the default --depth-scale (5000, or 1000 for frames; not given on the\n"
    "command line nor in --camera-file) also within 0.8-6 m when another common scale (1000, 5000,\n"
    "1) puts it there.\n"
    "Otherwise the conversion is refused, naming the scale that fits; --force converts anyway.\n"
    "\n"
    "Exit status: 0 success, 1 bad input (the message names the file and line) or a depth scale that\n"
    "does not fit the depth images, 2 bad command line, 130 interrupted. On failure no OUT.bag is\n"
    "written (an existing one is left as it was).\n";
}  // namespace

Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(
      kUsage,
      {Flag::text("--dataset", "DIR", "dataset directory (required)", &options.dataset),
       Flag::text("--layout", "L",
                  "tum or frames (default: tum when DIR has rgb.txt or depth.txt,\n"
                  "frames when it has frame-NNNNNN.depth.* files)",
                  &options.layout),
       Flag::number("--rate", "HZ", "frames layout: frames per second of its stamps (default 30)", &options.rate),
       Flag::text("--output", "OUT.bag", "bag to write (required); written as OUT.bag.tmp, renamed on success",
                  &options.output),
       Flag::number("--depth-scale", "S",
                    "raw depth units per metre (default 5000, TUM's; 1000, millimetres,\n"
                    "for the frames layout)",
                    &options.depth_scale),
       Flag::number("--fx", "F",
                    "intrinsics (default TUM freiburg1: 517.3 516.5 318.6 255.3; frames\n"
                    "layout: camera-intrinsics.txt, else 7-Scenes' 585 585 320 240)",
                    &options.fx)
           .shownAs("--fx F --fy F --cx C --cy C"),
       Flag::number("--fy", "F", "", &options.fy), Flag::number("--cx", "C", "", &options.cx),
       Flag::number("--cy", "C", "", &options.cy),
       Flag::text("--camera-file", "FILE",
                  "intrinsics as 'key: value' lines (a YAML subset, '#' comments), keys\n"
                  "fx, fy, cx, cy, depth_scale, and optionally width, height (checked\n"
                  "against the images); flags on the command line override the file",
                  &options.camera_file),
       Flag::text("--depth-encoding", "E", "32FC1 (default) or 16UC1", &options.depth_encoding),
       Flag::text("--depth-topic", "T",
                  "depth image topic (default /camera/depth/image, or\n"
                  "/camera/depth/image_raw for 16UC1)",
                  &options.depth_topic),
       Flag::text("--groundtruth", "FILE", "ground truth trajectory (default DIR/groundtruth.txt if it exists)",
                  &options.groundtruth),
       Flag::toggle("--no-groundtruth", "do not write /tf", &options.no_groundtruth),
       Flag::number("--max-difference", "S", "largest depth/color stamp difference of a pair (default 0.02 s)",
                    &options.max_difference),
       Flag::custom("--max-frames", "N", "stop after N frames (default: all)",
                    [&](const char* value) {
                      const double frames = numberFlag("--max-frames", value);
                      if (frames < 1 || frames != std::floor(frames))
                        throw UsageError("--max-frames expects a positive integer");
                      options.max_frames = static_cast<long>(frames);
                    }),
       Flag::text("--compression", "C", "none (default), lz4 or bz2", &options.compression),
       Flag::toggle("--force", "convert even when the depth scale does not fit the depth images\n"
                    "(see 'Depth scale check' below)",
                    &options.force)},
      kEpilogue, 25)
      .parse(argc, argv);
  if (options.dataset.empty())
    throw UsageError("--dataset DIR is required");
  if (options.output.empty())
    throw UsageError("--output OUT.bag is required");
  if (options.depth_encoding != "32FC1" && options.depth_encoding != "16UC1")
    throw UsageError("--depth-encoding must be 32FC1 or 16UC1");
  if (options.compression != "none" && options.compression != "lz4" && options.compression != "bz2")
    throw UsageError("--compression must be none, lz4 or bz2");
  if (options.max_difference <= 0.0)
    throw UsageError("--max-difference must be positive");
  if (!options.layout.empty() && options.layout != "tum" && options.layout != "frames")
    throw UsageError("--layout must be tum or frames, got '" + options.layout + "'");
  if (!std::isnan(options.rate) && options.rate <= 0.0)
    throw UsageError("--rate must be positive");
  if (!std::isnan(options.depth_scale) && options.depth_scale <= 0.0)
    throw UsageError("--depth-scale must be positive");
  for (const double focal : {options.fx, options.fy})
    if (!std::isnan(focal) && focal <= 0.0)
      throw UsageError("--fx and --fy must be positive");
  if (options.depth_topic.empty())
    options.depth_topic = options.depth_encoding == "32FC1" ? "/camera/depth/image" : "/camera/depth/image_raw";
  return options;
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
