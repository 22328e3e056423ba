#pragma once
// What make_fault_bag writes: its fixed fault script, or the scripted path with the faults of a
// real recording that the command line asks for (--blackout, --wall, --swap-stamps, --drop, --pause).
#include <string>
#include <vector>

#include "fault_bag_writer.h"

namespace kinect_mapping
{
namespace make_fault_bag
{
/// The fixed script of bad input among path frames that test_faults replays.
void writeFixedScript(FaultBagWriter* bag);

/// Path frames [start, start + count).
struct FrameRun
{
  long start = 0;
  long count = 0;
};

/// No frame for `seconds` from path frame `start` on; the camera goes on along the path.
struct Pause
{
  long start = 0;
  double seconds = 0.0;
};

/// The faults of a recording, as the command line gives them.
struct PathFaults
{
  std::vector<FrameRun> blackouts;
  std::vector<FrameRun> walls;
  std::vector<FrameRun> drops;
  std::vector<double> swaps;  ///< path times (s)
  std::vector<Pause> pauses;
  /// The path's length (s); 0: long enough for the faults and some frames after them.
  double seconds = 0.0;
  double rate = 15.0;  ///< path frames per second of path time

  bool any() const
  {
    return !blackouts.empty() || !walls.empty() || !drops.empty() || !swaps.empty() || !pauses.empty();
  }
};

/// "START:N" of `flag`: a path frame >= 0 and a count >= 1; UsageError otherwise.
FrameRun parseFrameRun(const std::string& flag, const char* value);
/// "START:SECONDS" of --pause: a path frame >= 0 and a positive number of seconds.
Pause parsePause(const char* value);

enum class FrameFault
{
  None,
  Blackout,    ///< all-zero depth
  Wall,        ///< a blank wall fills the view
  Dropped,     ///< not written
  SwapFirst,   ///< carries the next frame's stamp
  SwapSecond   ///< carries the previous frame's stamp
};

/// One frame of the path as it is written.
struct PathFrame
{
  long index = 0;
  double path_time = 0.0;   ///< where the camera is on the path (s)
  double stamp_time = 0.0;  ///< the path time its header stamp says (another frame's when swapped)
  FrameFault fault = FrameFault::None;
  double pause_before = 0.0;  ///< seconds of the pauses that end at this frame
};

/// The path's frames with `faults` on them; UsageError for a fault past the path's end or two on
/// one frame.
std::vector<PathFrame> planPath(const PathFaults& faults);

/// Writes `frames` (from planPath) with their announcements.
void writePathFaults(const std::vector<PathFrame>& frames, FaultBagWriter* bag);
}  // namespace make_fault_bag
}  // namespace kinect_mapping
