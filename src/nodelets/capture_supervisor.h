#pragma once
// The capture nodelet's device: opened with back-off (on the caller's thread, a timer of a queue of
// its own, so that neither onInit nor the manager's threads wait for USB), closed and opened again
// when it goes away or stops sending frames, streaming what is wanted; its state on /diagnostics.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <ros/console.h>
#include <ros/time.h>

#include <kinect_mapping/capture_device.h>

#include "capture_parameters.h"
#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
class CaptureSupervisor
{
public:
  /// Logs a message of the nodelet's (with its name).
  using Log = std::function<void(ros::console::levels::Level, const std::string&)>;

  CaptureSupervisor(const CaptureParameters& parameters, CaptureDevice::FrameCallback frame, Log log)
    : p_(parameters), frame_(std::move(frame)), log_(std::move(log)), backoff_(p_.retry_interval)
  {
    depth_output_.watch(false);
    color_output_.watch(false);
  }

  ~CaptureSupervisor() { close(); }

  /// Closes the device: no frame comes after it returns.
  void close()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    device_.reset();
  }

  /// Streams the ones that have listeners (and remembers them for a device opened later).
  void want(bool depth, bool color)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    want_depth_ = depth;
    want_color_ = color;
    updateStreams();
  }

  /// A frame came (for the timeout of a live device).
  void frameArrived() { last_frame_ = ros::WallTime::now().toSec(); }
  RateMonitor& output(bool depth) { return depth ? depth_output_ : color_output_; }

  /// Opens with back-off, and closes a device that has gone.
  void poll()
  {
    const double now = ros::WallTime::now().toSec();
    std::unique_ptr<CaptureDevice> gone;
    std::string reason;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (device_)
      {
        if (device_->lost())
          reason = "the device was disconnected";
        else if (p_.live && streaming_ && now - last_frame_ > p_.frame_timeout)
          reason = "no frames for " + std::to_string(p_.frame_timeout) + " s";
        if (reason.empty()) return;
        gone = std::move(device_);
        updateState(false, false);
      }
    }
    if (gone)
    {
      log_(ros::console::levels::Warn, gone->description() + ": " + reason + "; opening it again");
      setOpenError(gone->description() + ": " + reason);
      gone.reset();
      backoff_ = p_.retry_interval;
      next_attempt_ = now + p_.retry_interval;
      return;
    }
    if (now < next_attempt_) return;
    std::string error;
    std::unique_ptr<CaptureDevice> device = makeCaptureDevice(p_.backend, &error);
    if (device)
    {
      device->setFrameCallback(frame_);
      if (!device->open(p_.settings, &error)) device.reset();
    }
    if (!device)
    {
      // One message per cause, repeated only every 30 s while it lasts.
      if (error != last_error_ || now - last_error_time_ > 30.0)
      {
        const std::string what = p_.settings.device.empty() ? "the first device" : "'" + p_.settings.device + "'";
        char backoff[32];
        std::snprintf(backoff, sizeof(backoff), "%.1f", p_.max_retry_interval);
        log_(ros::console::levels::Error, "Cannot open " + what + " with backend " + p_.backend +
                                              " (trying again, backing off to every " + backoff + " s): " + error);
        last_error_ = error;
        last_error_time_ = now;
      }
      setOpenError(error);
      next_attempt_ = now + backoff_;
      backoff_ = std::min(2.0 * backoff_, p_.max_retry_interval);
      return;
    }
    log_(ros::console::levels::Info, "Opened " + device->description());
    last_error_.clear();
    setOpenError("");
    backoff_ = p_.retry_interval;
    std::lock_guard<std::mutex> lock(mutex_);
    device_ = std::move(device);
    updateStreams();
  }

  /// ERROR without a device; with one, the rate of the depth images (of the color ones when only
  /// they are wanted), WARN when they stop.
  void report(DiagnosticStatus& status) const
  {
    const bool color_only = !depth_output_.active() && color_output_.active();
    (color_only ? color_output_ : depth_output_).report(status);
    status.add(color_only ? "depth_output_rate" : "color_output_rate",
               formatSeconds((color_only ? depth_output_ : color_output_).rate()));
    std::lock_guard<std::mutex> lock(state_mutex_);
    if (device_description_.empty())
      status.summary(DiagnosticStatus::ERROR, open_error_.empty() ? "opening the device" : "no device: " + open_error_);
    status.add("backend", p_.backend);
    status.add("device", device_description_.empty() ? "none" : device_description_);
    if (!open_error_.empty()) status.add("last_error", open_error_);
  }

private:
  // Runs the streams wanted; mutex_ held.
  void updateStreams()
  {
    if (!device_) return;
    const bool depth = want_depth_, color = want_color_;
    if (depth || color) last_frame_ = ros::WallTime::now().toSec();  // the timeout counts from the start
    std::string error;
    if (!device_->setStreams(depth, color, &error) && ros::WallTime::now().toSec() - last_stream_error_ > 10.0)
    {
      last_stream_error_ = ros::WallTime::now().toSec();
      log_(ros::console::levels::Error, error);
    }
    streaming_ = depth || color;
    updateState(depth, color);
  }

  // Which streams the diagnostics watch, and the device they name; mutex_ held.
  void updateState(bool depth, bool color)
  {
    depth_output_.watch(depth);
    color_output_.watch(color);
    std::lock_guard<std::mutex> lock(state_mutex_);
    device_description_ = device_ ? device_->description() : "";
  }

  void setOpenError(const std::string& error)
  {
    std::lock_guard<std::mutex> lock(state_mutex_);
    open_error_ = error;
  }

  const CaptureParameters p_;
  CaptureDevice::FrameCallback frame_;
  Log log_;
  // Before the device, whose callbacks use them.
  RateMonitor depth_output_{"output", "depth image"}, color_output_{"output", "color image"};
  mutable std::mutex state_mutex_;  // device_description_, open_error_: read by the diagnostics
  std::string device_description_, open_error_;
  std::mutex mutex_;  // device_, streaming_ and the streams wanted
  std::unique_ptr<CaptureDevice> device_;
  bool streaming_ = false, want_depth_ = false, want_color_ = false;
  double next_attempt_ = 0, backoff_ = 1.0, last_error_time_ = 0, last_stream_error_ = -1e9;
  std::string last_error_;
  std::atomic<double> last_frame_{0};
};
}  // namespace kinect_mapping
