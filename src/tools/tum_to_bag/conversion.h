#pragma once
// The conversion: the dataset's frames, camera_info and ground truth into a bag.
#include <cstddef>
#include <stdexcept>
#include <string>

#include "options.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
/// Thrown by convert() between frames after Ctrl-C or SIGTERM.
struct Interrupted : std::runtime_error
{
  Interrupted() : std::runtime_error("interrupted") {}
};

/// Ctrl-C stops between frames so that the temporary bag is removed; a second one kills at once.
void installInterruptHandler();

struct Summary
{
  size_t frames = 0;
  size_t depth_entries = 0;
  size_t rgb_entries = 0;
  size_t groundtruth_poses = 0;
  int width = 0;
  int height = 0;
};

/// Writes the bag of `options.dataset` in `layout` (tum or frames) to `bag_path`.
Summary convert(const Options& options, const std::string& layout, const std::string& bag_path);
}  // namespace tum_to_bag
}  // namespace kinect_mapping
