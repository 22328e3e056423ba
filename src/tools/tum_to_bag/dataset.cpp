#include "dataset.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace kinect_mapping
{
namespace tum_to_bag
{
void shiftEarlyStamps(Dataset* dataset)
{
  double first = std::numeric_limits<double>::infinity();
  for (const Frame& frame : dataset->frames)
    first = std::min({first, frame.depth.timestamp, frame.color.timestamp});
  if (first >= 1.0)
    return;
  const double offset = std::ceil(1.0 - first);
  for (Frame& frame : dataset->frames)
  {
    frame.depth.timestamp += offset;
    frame.color.timestamp += offset;
  }
  for (StampedPose& pose : dataset->groundtruth)
    pose.timestamp += offset;
  std::fprintf(stderr,
               "tum_to_bag: the stamps start at %.6f s, too early for a bag (time 0 cannot be stored): all stamps, "
               "ground truth too, shifted by +%.0f s\n",
               first, offset);
}

Image16 readDepthEntry(const ListEntry& entry)
{
  try
  {
    return readDepthImage(entry.path);
  }
  catch (const std::exception& error)
  {
    throw std::runtime_error(entry.failure(error));
  }
}

Image8 readColorEntry(const ListEntry& entry)
{
  try
  {
    return readColorImage(entry.path, 3);
  }
  catch (const std::exception& error)
  {
    throw std::runtime_error(entry.failure(error));
  }
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
