#pragma once
// Section 0: the cost of our FPFH pipeline on 640x480 room frames.
#include <sstream>
#include <vector>

#include "inputs.h"
#include "options.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
/// Appends section 0, timing the pcl/pairwise pairs among `sets`.
void timingSection(std::ostringstream& md, const std::vector<PairSet>& sets, const Options& options);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
