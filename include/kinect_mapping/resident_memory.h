#pragma once
/// The calling process's resident memory, for the memory figures of map_bag and the map's diagnostics.
#include <cstddef>

namespace kinect_mapping
{
/// Resident set size in bytes (VmRSS of /proc/self/status); 0 where there is none.
size_t residentBytes();
}  // namespace kinect_mapping
