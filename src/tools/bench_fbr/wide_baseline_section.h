#pragma once
// Section 4: wide baselines, each method from the identity, with how often a method's "converged"
// is right (precision) beside how often it finds the right answer.
#include <sstream>

#include "inputs.h"
#include "options.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
/// Appends section 4, rendering simulated frames with `sim`.
void wideBaselineSection(std::ostringstream& md, SimulatedFrames& sim, const Options& options);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
