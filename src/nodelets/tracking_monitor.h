#pragma once
// What the odometry nodelet says of its frames: the tracking state on /diagnostics, and the
// warnings about a frame's stamp and about a frame not tracked.
#include <algorithm>
#include <cctype>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include <ros/ros.h>

#include <kinect_mapping/frame_stamps.h>
#include <kinect_mapping/odometry.h>

#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
/// What /diagnostics says of the odometry's frames: its own lock, as the frames hold the
/// nodelet's while they register.
class TrackingMonitor
{
public:
  void dropped()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++dropped_;
  }
  void update(const OdometryUpdate& update)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_;
    last_tracked_ = update.tracked;
    recovered_ += update.recovered;
    time_restarts_ += update.restarted;
    if (update.tracked)
    {
      consecutive_lost_ = 0;
      return;
    }
    ++lost_;
    ++consecutive_lost_;
    last_reason_ = update.reason;
    // An untracked keyframe: lost for max_lost_frames, the odometry restarts from this frame.
    if (update.keyframe)
    {
      ++loss_restarts_;
      last_loss_restart_ = ros::WallTime::now().toSec();
    }
  }
  /// tracking: tracked | lost (the last frame was not tracked) | relocalizing (tracked again, within
  /// kRelocalizing s of a restart after a loss: the map waits for a loop closure to place the new
  /// track) | waiting (no frame yet); WARN unless tracked.
  void report(DiagnosticStatus& status) const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double since_restart = ros::WallTime::now().toSec() - last_loss_restart_;
    std::string state = "tracked";
    if (frames_ == 0)
      state = "waiting";
    else if (!last_tracked_)
    {
      state = "lost";
      status.mergeSummary(DiagnosticStatus::WARN, "lost: " + std::to_string(consecutive_lost_) +
                                                      " frames not tracked: " + last_reason_);
    }
    else if (loss_restarts_ > 0 && since_restart < kRelocalizing)
    {
      state = "relocalizing";
      status.mergeSummary(DiagnosticStatus::WARN, "relocalizing: lost track and restarted " +
                                                      formatSeconds(since_restart) + " s ago");
    }
    else if (status.level == DiagnosticStatus::OK && status.message.rfind("idle", 0) != 0)
      status.message = "tracked; " + status.message;
    status.add("tracking", state);
    status.add("frames", std::to_string(frames_));
    status.add("frames_lost", std::to_string(lost_));
    status.add("consecutive_lost", std::to_string(consecutive_lost_));
    status.add("frames_dropped", std::to_string(dropped_));
    status.add("frames_recovered", std::to_string(recovered_));
    status.add("loss_restarts", std::to_string(loss_restarts_));
    status.add("time_restarts", std::to_string(time_restarts_));
    if (!last_reason_.empty()) status.add("last_lost_reason", last_reason_);
  }

private:
  static constexpr double kRelocalizing = 5.0;
  mutable std::mutex mutex_;
  size_t frames_ = 0, lost_ = 0, consecutive_lost_ = 0, dropped_ = 0, recovered_ = 0, loss_restarts_ = 0,
         time_restarts_ = 0;
  bool last_tracked_ = false;
  double last_loss_restart_ = 0.0;
  std::string last_reason_;
};

/// Under the simulated clock, whether a frame's stamp is not after the clock. The core's odometry
/// applies the stamp policy itself (FrameStampMonitor); this is what only a ROS clock can tell.
inline bool beforeTheClock(const ros::Time& stamp, std::string* warning)
{
  // A frame stamped well after the clock is from before a jump back (a looping bag) that the
  // chain is still working off: its transforms would land in the listeners' freshly cleared tf
  // buffers, at stamps the new pass reaches again.
  if (!ros::Time::isSimTime() || ros::Time::now().isZero() || stamp <= ros::Time::now() + ros::Duration(0.25))
    return true;
  *warning = "Dropping a frame at " + std::to_string(stamp.toSec()) + " s, after the clock: from before the clock jumped back";
  return false;
}

/// What the frame's stamp said (dropped, frames missing upstream, a long gap), for a warning;
/// empty when nothing, and for a restart, which is warned of on its own.
inline std::string stampWarning(const OdometryUpdate& update, double stamp)
{
  const StampCheck& check = update.stamp_check;
  if (check.verdict == StampVerdict::Ok || check.verdict == StampVerdict::Restart) return "";
  return (check.accept ? "Frame at " : "Dropping the frame at ") + std::to_string(stamp) + " s: " + check.reason;
}

/// The warnings (kind to throttle by, text) about the odometry's update of the frame at `stamp`.
inline std::vector<std::pair<std::string, std::string>> trackingWarnings(const OdometryUpdate& update, double stamp,
                                                                         RegistrationMethod method)
{
  std::vector<std::pair<std::string, std::string>> warnings;
  if (update.tracked) return warnings;
  // Throttled per kind of reason: its text without the numbers.
  std::string kind = update.reason;
  kind.erase(std::remove_if(kind.begin(), kind.end(), [](char c) { return std::isdigit(c) || c == '.'; }), kind.end());
  warnings.emplace_back(kind, "Frame at " + std::to_string(stamp) + " s not tracked, keeping the previous pose: " +
                                  update.reason);
  // A restart after a loss is where a user asks what to change: say what helps far-apart frames.
  if (update.keyframe)
    warnings.emplace_back("lost track", "Lost track: the odometry restarts from the frame at " + std::to_string(stamp) +
                                            " s. Frames far apart (hand-held motion, a low frame rate) track better with " +
                                            (method == RegistrationMethod::FbrIcp ? std::string()
                                                                                  : std::string("method:=fbr_icp and ")) +
                                            "config:=$(rospack find kinect_mapping)/config/handheld.yaml");
  return warnings;
}
}  // namespace kinect_mapping
