#pragma once
// Section 3: odometry with icp and fbr_icp on a simulated sequence at a fifth of its frames.
#include <sstream>

#include "inputs.h"
#include "options.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
/// Appends section 3, rendering the frames with `sim`.
void sequenceSection(std::ostringstream& md, SimulatedFrames& sim, const Options& options);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
