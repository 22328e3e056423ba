#pragma once
/// Saving maps and trajectories without ever leaving a half-written file: each is written to a
/// temporary file beside its path and renamed over it only once complete.
#include <cstddef>
#include <string>
#include <vector>

#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
enum class MapFileFormat
{
  Pcd,  ///< binary PCD
  Ply   ///< binary little-endian PLY
};

/// "pcd" | "ply" (case-insensitive).
bool parseMapFileFormat(const std::string& name, MapFileFormat* format);
/// The format a path's extension names (.pcd, .ply, case-insensitive).
bool mapFileFormatFromPath(const std::string& path, MapFileFormat* format);
std::string toString(MapFileFormat format);

struct SaveResult
{
  bool success = false;
  /// What was written, or why nothing was.
  std::string message;
  /// Points or poses written.
  size_t count = 0;
};

/// Writes `cloud` to `path` in `format` (an empty cloud is a valid file with zero points). On any
/// failure the temporary file is removed and an existing file at `path` is left as it was.
SaveResult saveCloudAtomically(const Cloud& cloud, const std::string& path, MapFileFormat format);
/// The same for a trajectory in the TUM format (see writeTumTrajectory).
SaveResult saveTrajectoryAtomically(const Trajectory& trajectory, const std::string& path);
/// Writes the trajectory segments that no loop placed with the main one, `dir`/01.txt, 02.txt, ...
/// (TUM format, each atomically), after removing the NN.txt files of an earlier save; with no
/// segment, `dir` is removed if that leaves it empty. `count` is the segments written.
SaveResult saveTrajectorySegments(const std::vector<Trajectory>& segments, const std::string& dir);

/// Reads a map written by saveCloudAtomically, PCD or PLY as the extension says, into `cloud`
/// (an empty map is a success). A missing, truncated or unreadable file returns false with the
/// reason in `error` and leaves `cloud` empty.
bool loadCloud(const std::string& path, Cloud* cloud, std::string* error);
}  // namespace kinect_mapping
