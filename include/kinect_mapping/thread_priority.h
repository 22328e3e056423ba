#pragma once
/// Scheduling priority of the calling thread, for work that must yield to the per-frame path.
#include <string>

namespace kinect_mapping
{
/// Raises the calling thread's nice value by `increment` (Linux: threads have nice values of their
/// own), so that a background thread (loop closure, map rebuilds) takes only the CPU the odometry
/// leaves. False with the reason where the system refuses or has no per-thread priority.
bool lowerThreadPriority(int increment, std::string* error);
}  // namespace kinect_mapping
