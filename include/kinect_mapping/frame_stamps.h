#pragma once
/// Checks on the stamps of a stream of frames: what a camera driver, a bag or a slow consumer can
/// do to them (stamp 0, repeats, reordering, a bag looping, frames dropped, long gaps).
#include <deque>
#include <string>

namespace kinect_mapping
{
enum class StampVerdict
{
  Ok,
  Zero,           ///< stamp 0: a driver that never set it; dropped
  Duplicate,      ///< the previous frame's stamp again; dropped
  OutOfOrder,     ///< a little earlier than the previous frame; dropped
  Restart,        ///< much earlier: a bag that looped; accepted, the consumer restarts
  FramesDropped,  ///< a gap of several frame periods: a queue overflowed upstream; accepted
  LongGap         ///< no frame for a long time: the camera may have moved anywhere; accepted
};

struct FrameStampSettings
{
  /// A frame at most this much earlier (s) than the previous one is out of order and dropped;
  /// earlier still is a bag that looped. Two frames in a row earlier by less mean a bag loop too.
  double max_reorder = 1.0;
  /// A gap of more than this many typical frame periods means frames were dropped on the way.
  double dropped_gap_factor = 2.5;
  /// A gap longer than this (s) is reported as a long gap.
  double long_gap = 5.0;
  /// Stamps within this (s) are the same: PCL headers keep microseconds.
  double same_stamp = 1e-6;
};

struct StampCheck
{
  StampVerdict verdict = StampVerdict::Ok;
  /// The frame should be processed (the verdicts that are not Zero, Duplicate or OutOfOrder).
  bool accept = true;
  /// Seconds since the previous accepted frame (negative when earlier), 0 for the first.
  double gap = 0.0;
  /// Frames missing before this one, estimated from the typical period (FramesDropped).
  int dropped = 0;
  /// What happened, for a warning; empty for Ok.
  std::string reason;
};

/// Remembers the last accepted stamp and the typical frame period (the median of recent gaps).
class FrameStampMonitor
{
public:
  explicit FrameStampMonitor(const FrameStampSettings& settings = FrameStampSettings()) : settings_(settings) {}

  /// Classifies `stamp` (s) against the frames before it; an accepted frame becomes the previous one.
  StampCheck check(double stamp);
  /// Forgets the previous frames.
  void reset();
  /// The median of the recent gaps (s); 0 until there are three.
  double typicalPeriod() const;

private:
  FrameStampSettings settings_;
  bool has_previous_ = false;
  double previous_ = 0.0;
  int out_of_order_in_a_row_ = 0;
  std::deque<double> gaps_;
};

/// "ok", "zero stamp", "duplicate stamp", ...: the verdict's name.
std::string toString(StampVerdict verdict);
}  // namespace kinect_mapping
