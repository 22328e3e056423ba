#pragma once
// The intrinsics and the depth scale the bag's camera_info and depth images get.
#include <string>

#include "options.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
struct Camera
{
  double fx = 517.3, fy = 516.5, cx = 318.6, cy = 255.3;
  double depth_scale = 5000.0;
  bool depth_scale_given = false;  // on the command line or in the camera file
  int width = 0, height = 0;  // 0 = taken from the images
};

/// `camera` with the values of a --camera-file: "key: value" lines (fx, fy, cx, cy, depth_scale, width,
/// height), '#' comments.
Camera readCameraFile(const std::string& path, Camera camera);

// Intrinsics and depth scale: the layout's defaults, then camera-intrinsics.txt (frames), then
// --camera-file, then the flags.
Camera cameraFor(const Options& options, const std::string& layout);
}  // namespace tum_to_bag
}  // namespace kinect_mapping
