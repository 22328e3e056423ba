// The scripted path with the faults a real recording has, each frame announced on /fault with
// what the chain does with it at its default settings.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include <kinect_mapping/frame_stamps.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/ros/simulated_frame_messages.h>

#include "../command_line.h"
#include "scripts.h"

namespace kinect_mapping
{
namespace make_fault_bag
{
namespace
{
// Past this the path is no test bag any more; it also bounds the frame numbers accepted.
constexpr double kMaxSeconds = 3600.0;
// The default path: at least this long, and this long after its last fault.
constexpr double kDefaultSeconds = 12.0;
constexpr double kAfterTheLastFault = 2.0;
// --wall: where the wall stands in front of the camera (m).
constexpr double kWallDistance = 1.5;
// Up to this much path time without a view of the room (s), the odometry's prediction over the
// gap (the last motion per second) lands within ICP's reach on the scripted path: the next frame
// is tracked. After a longer gap it may be lost; the announcements follow the odometry's defaults
// (max_lost_frames, the stamps' long_gap).
constexpr double kSureGap = 0.75;

std::string seconds(double s)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%g", s);
  return text;
}

std::string runText(const std::string& flag, const FrameRun& run)
{
  return flag + " " + std::to_string(run.start) + ":" + std::to_string(run.count);
}

// The path times of path frames 0, 1, ...: the frame period, and each pause before a frame.
class PathClock
{
public:
  explicit PathClock(const PathFaults& faults) : faults_(faults) {}

  double time(long k)
  {
    while (static_cast<long>(times_.size()) <= k)
    {
      const long i = static_cast<long>(times_.size());
      shift_ += pauseBefore(i);
      times_.push_back(i / faults_.rate + shift_);
    }
    return times_[k];
  }

  double pauseBefore(long k) const
  {
    double total = 0.0;
    for (const Pause& pause : faults_.pauses)
      if (pause.start == k) total += pause.seconds;
    return total;
  }

  /// The frame nearest path time `t` (the earlier one of two as near).
  long nearest(double t)
  {
    long k = 0;
    while (time(k) < t) ++k;
    return k > 0 && t - time(k - 1) <= time(k) - t ? k - 1 : k;
  }

private:
  const PathFaults& faults_;
  std::vector<double> times_;
  double shift_ = 0.0;
};
}  // namespace

FrameRun parseFrameRun(const std::string& flag, const char* value)
{
  const std::string text = value;
  const size_t colon = text.find(':');
  const auto bad = [&] {
    return UsageError(flag + " expects START:N, the first path frame (a whole number >= 0) and how many frames "
                             "(>= 1), got '" + text + "'");
  };
  if (colon == std::string::npos) throw bad();
  FrameRun run;
  try
  {
    run.start = integerFlag(flag, text.substr(0, colon).c_str(), 0);
    run.count = integerFlag(flag, text.substr(colon + 1).c_str(), 1);
  }
  catch (const UsageError&)
  {
    throw bad();
  }
  return run;
}

Pause parsePause(const char* value)
{
  const std::string text = value;
  const size_t colon = text.find(':');
  const auto bad = [&] {
    return UsageError("--pause expects START:SECONDS, the path frame that comes SECONDS late (a whole number "
                      ">= 0) and for how long (s, > 0), got '" + text + "'");
  };
  if (colon == std::string::npos) throw bad();
  Pause pause;
  try
  {
    pause.start = integerFlag("--pause", text.substr(0, colon).c_str(), 0);
    pause.seconds = numberFlag("--pause", text.substr(colon + 1).c_str());
  }
  catch (const UsageError&)
  {
    throw bad();
  }
  if (!(pause.seconds > 0.0)) throw bad();
  return pause;
}

std::vector<PathFrame> planPath(const PathFaults& faults)
{
  if (!(faults.rate > 0.0 && faults.rate <= 100.0)) throw UsageError("--rate must be in (0, 100] Hz");
  if (faults.seconds < 0.0 || faults.seconds > kMaxSeconds)
    throw UsageError("--seconds must be positive and at most " + seconds(kMaxSeconds));
  // Frame numbers past the longest path are refused before the clock is asked for them.
  const long max_frames = static_cast<long>(std::ceil(kMaxSeconds * faults.rate));
  const auto refuse = [&](const std::string& what) {
    return UsageError(what + " goes past the longest path (" + seconds(kMaxSeconds) + " s, " +
                      std::to_string(max_frames) + " frames at " + seconds(faults.rate) + " Hz)");
  };
  for (const auto* runs : {&faults.blackouts, &faults.walls, &faults.drops})
    for (const FrameRun& run : *runs)
      if (run.start + run.count > max_frames) throw refuse("a fault at path frame " + std::to_string(run.start));
  for (const Pause& pause : faults.pauses)
    if (pause.start >= max_frames) throw refuse("--pause at path frame " + std::to_string(pause.start));
  double pauses = 0.0;
  for (const Pause& pause : faults.pauses) pauses += pause.seconds;
  if (pauses > kMaxSeconds) throw UsageError("the pauses add up to more than " + seconds(kMaxSeconds) + " s");
  for (const double t : faults.swaps)
    if (t < 0.0 || t > kMaxSeconds)
      throw UsageError("--swap-stamps expects a path time in [0, " + seconds(kMaxSeconds) + "] s, got " + seconds(t));

  PathClock clock(faults);
  std::vector<long> swap_frames;
  for (const double t : faults.swaps) swap_frames.push_back(clock.nearest(t));

  long last = 0;  // the last frame a fault touches
  for (const auto* runs : {&faults.blackouts, &faults.walls, &faults.drops})
    for (const FrameRun& run : *runs) last = std::max(last, run.start + run.count - 1);
  for (const Pause& pause : faults.pauses) last = std::max(last, pause.start);
  for (const long k : swap_frames) last = std::max(last, k + 1);
  const double length =
      faults.seconds > 0.0 ? faults.seconds : std::max(kDefaultSeconds, clock.time(last) + kAfterTheLastFault);
  if (length > kMaxSeconds) throw refuse("the path its faults need");

  long total = 0;
  while (clock.time(total) < length - 1e-6) ++total;
  if (total < 2) throw UsageError("--seconds " + seconds(length) + " holds fewer than 2 path frames");

  std::vector<PathFrame> frames(static_cast<size_t>(total));
  std::vector<std::string> causes(frames.size());
  const auto mark = [&](long k, FrameFault fault, const std::string& cause) {
    if (k >= total)
      throw UsageError(cause + " goes past the path's end: path frames 0-" + std::to_string(total - 1) + " in " +
                       seconds(length) + " s (--seconds sets the length)");
    if (frames[k].fault != FrameFault::None)
      throw UsageError("path frame " + std::to_string(k) + " has two faults: " + causes[k] + " and " + cause);
    frames[k].fault = fault;
    causes[k] = cause;
  };
  for (const FrameRun& run : faults.blackouts)
    for (long k = run.start; k < run.start + run.count; ++k) mark(k, FrameFault::Blackout, runText("--blackout", run));
  for (const FrameRun& run : faults.walls)
    for (long k = run.start; k < run.start + run.count; ++k) mark(k, FrameFault::Wall, runText("--wall", run));
  for (const FrameRun& run : faults.drops)
    for (long k = run.start; k < run.start + run.count; ++k) mark(k, FrameFault::Dropped, runText("--drop", run));
  for (size_t i = 0; i < faults.swaps.size(); ++i)
  {
    const std::string cause = "--swap-stamps " + seconds(faults.swaps[i]);
    mark(swap_frames[i], FrameFault::SwapFirst, cause);
    mark(swap_frames[i] + 1, FrameFault::SwapSecond, cause);
  }
  for (const Pause& pause : faults.pauses)
    if (pause.start >= total)
      throw UsageError("--pause " + std::to_string(pause.start) + ":" + seconds(pause.seconds) +
                       " goes past the path's end: path frames 0-" + std::to_string(total - 1) + " in " +
                       seconds(length) + " s (--seconds sets the length)");

  for (long k = 0; k < total; ++k)
  {
    PathFrame& frame = frames[k];
    frame.index = k;
    frame.path_time = frame.stamp_time = clock.time(k);
    frame.pause_before = clock.pauseBefore(k);
  }
  const double max_reorder = FrameStampSettings().max_reorder;
  for (long k = 0; k + 1 < total; ++k)
  {
    if (frames[k].fault != FrameFault::SwapFirst) continue;
    // Further apart, the second frame would be a bag looping (a restart), not a late frame.
    if (frames[k + 1].path_time - frames[k].path_time > max_reorder)
      throw UsageError(causes[k] + ": path frames " + std::to_string(k) + " and " + std::to_string(k + 1) +
                       " are more than " + seconds(max_reorder) + " s apart (a pause between them)");
    std::swap(frames[k].stamp_time, frames[k + 1].stamp_time);
  }
  return frames;
}

void writePathFaults(const std::vector<PathFrame>& frames, FaultBagWriter* bag)
{
  const OdometrySettings odometry;
  std::set<std::string> warned;
  // A warning is required only the first time in the bag: later ones may fall in its throttle
  // period (5 s of wall time, however fast the bag is replayed).
  const auto once = [&warned](const std::string& text) { return warned.insert(text).second ? text : std::string(); };
  // What the odometry has seen: the path time of its last frame with the room in view, and the
  // stamp of the last frame it took at all (a wall's too).
  bool seen_room = false, seen_any = false;
  double last_room_time = 0.0, last_stamp_time = 0.0;
  // After a long gap: frames left that may be lost, and whether poses still hold from the start.
  int unsure_left = 0;
  bool absolute = true;
  long dropped_before = 0;
  for (const PathFrame& frame : frames)
  {
    if (frame.fault == FrameFault::Dropped)
    {
      ++dropped_before;
      continue;
    }
    const Isometry truth = scriptedCameraPose(frame.path_time);
    const unsigned noise_sample = static_cast<unsigned>(frame.index);
    // Received when the camera is there: rosbag play shows the gaps.
    bag->receiveAt(1000.0 + frame.path_time);
    const std_msgs::Header h = bag->header(bag->stampOf(frame.stamp_time));
    std::string name, expect, warning;
    RenderedFrame image;
    bool room = false;  // the odometry tracks against this frame's view of the room
    switch (frame.fault)
    {
      case FrameFault::Blackout:
        image = bag->blank();
        name = "blackout (all-zero depth)";
        expect = "dropped";
        warning = once("0 finite with a normal");
        break;
      case FrameFault::Wall:
        image = bag->renderWall(truth, kWallDistance, noise_sample);
        name = "blank wall at 1.5 m";
        expect = "untracked";
        warning = once("not tracked");
        break;
      case FrameFault::SwapSecond:
        image = bag->render(truth, noise_sample);
        name = "stamps swapped: the previous frame's stamp";
        expect = "dropped";
        warning = once("out of order");
        break;
      case FrameFault::SwapFirst:
      case FrameFault::None:
      case FrameFault::Dropped:
        image = bag->render(truth, noise_sample);
        name = frame.fault == FrameFault::SwapFirst ? "stamps swapped: the next frame's stamp" : "good";
        room = true;
        break;
    }
    const bool reaches_odometry = expect != "dropped";
    const bool long_gap = seen_any && frame.stamp_time - last_stamp_time > odometry.stamps.long_gap;
    if (reaches_odometry && long_gap && warning.empty()) warning = once("no frame for");
    if (room)
    {
      if (unsure_left > 0)
      {
        expect = "either";
        --unsure_left;
      }
      else if (seen_room && frame.path_time - last_room_time > kSureGap)
      {
        // Lost or not, the frames that follow are checked by their steps: a loss restarts the
        // odometry from its last pose after max_lost_frames.
        expect = "either";
        unsure_left = odometry.max_lost_frames - 1;
        absolute = false;
      }
      else
        expect = absolute ? "tracked" : "steps";
      seen_room = true;
      last_room_time = frame.path_time;
    }
    if (reaches_odometry)
    {
      seen_any = true;
      last_stamp_time = std::max(last_stamp_time, frame.stamp_time);
    }
    if (frame.pause_before > 0.0) name += " after a pause of " + seconds(frame.pause_before) + " s";
    if (dropped_before > 0)
      name += " after " + std::to_string(dropped_before) + (dropped_before == 1 ? " dropped frame" : " dropped frames");
    dropped_before = 0;
    bag->write(name, expect, warning, toDepthMessage(image, h), bag->info(h), &truth);
  }
}
}  // namespace make_fault_bag
}  // namespace kinect_mapping
