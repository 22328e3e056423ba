#pragma once
// The frames of a dataset (depth and color file pairs with their stamps) and its ground truth, from
// a TUM layout (tum_dataset.cpp) or a 7-Scenes / 3DMatch one (frames_dataset.cpp).
#include <cstddef>
#include <exception>
#include <string>
#include <vector>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/trajectory.h>

#include "options.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
struct ListEntry
{
  double timestamp = 0.0;
  std::string path;  // resolved against the dataset directory
  std::string list_file;  // empty for a file found by its name (frames layout)
  size_t line = 0;

  std::string where() const { return list_file.empty() ? path : list_file + ":" + std::to_string(line); }
  // What goes before a message that names the file: its list line, if it has one.
  std::string prefix() const { return list_file.empty() ? "" : where() + ": "; }
  std::string failure(const std::exception& error) const { return prefix() + error.what(); }
};

// One depth image and its color image; the pair is written at the depth image's stamp.
struct Frame
{
  ListEntry depth;
  ListEntry color;
};

struct Dataset
{
  std::vector<Frame> frames;
  size_t depth_entries = 0;
  size_t color_entries = 0;
  Trajectory groundtruth;  // on the images' clock
  std::string depth_source;  // what the depth scale check names: depth.txt or the directory
};

/// rgb.txt and depth.txt paired by time (--max-difference, --max-frames), groundtruth.txt.
Dataset readTumDataset(const Options& options);

// The 7-Scenes / 3DMatch layout has no stamps: frame N is at 1 s + N / rate, so frame 0 is not at
// time 0, which rosbag cannot store.
Dataset readFramesDataset(const Options& options, double rate);

// tum when the directory has a TUM list, frames when it has frame files.
std::string detectLayout(const std::string& directory);

// Stamps below 1 s, 0 above all, cannot be written as they are: rosbag refuses time 0 and ROS
// reads it as "the latest". Whole seconds keep the fractions as the files have them.
void shiftEarlyStamps(Dataset* dataset);

/// The depth image of `entry`; an error names its list line.
Image16 readDepthEntry(const ListEntry& entry);

/// The color image of `entry` as RGB; an error names its list line.
Image8 readColorEntry(const ListEntry& entry);
}  // namespace tum_to_bag
}  // namespace kinect_mapping
