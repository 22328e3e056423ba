#pragma once
// Section 2: rotation / translation error and success rate per method, on every pair set.
#include <sstream>
#include <vector>

#include "inputs.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
/// Appends section 2; pairs without ground truth get their reference (referenceFor) here.
void accuracyTables(std::ostringstream& md, std::vector<PairSet>& sets);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
