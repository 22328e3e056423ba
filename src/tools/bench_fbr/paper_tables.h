#pragma once
// Section 1: the paper's Tables 1-3 (NARF, PFH, FPFH at three voxel sizes), ours and the PCL recipe.
#include <sstream>

#include "inputs.h"
#include "options.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
/// Appends section 1, registering pairs of `real` (the known-motion set).
void paperTables(std::ostringstream& md, const PairSet& real, const Options& options);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
