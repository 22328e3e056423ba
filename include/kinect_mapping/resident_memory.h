#pragma once
/// The calling process's resident memory, for the memory figures of map_bag and the map's diagnostics.
#include <cstddef>

namespace kinect_mapping
{
/// Resident set size in bytes (VmRSS of /proc/self/status); 0 where there is none.
size_t residentBytes();

/// Hands the allocator's free pages back to the system (glibc's malloc_trim; nothing elsewhere).
/// glibc keeps what a thread freed in that thread's arena, so the short-lived copies of a map
/// rebuild or a loop check, made on changing threads, otherwise raise the resident memory for good.
void releaseFreeMemory();
}  // namespace kinect_mapping
