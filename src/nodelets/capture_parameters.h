#pragma once
// The capture nodelet's parameters, checked, and its device clock.
#include <algorithm>
#include <mutex>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include <kinect_mapping/capture_device.h>

namespace kinect_mapping
{
struct CaptureParameters
{
  std::string backend = "openni2";
  CaptureSettings settings;
  bool live = true;  // a device, not an .oni recording
  int skip_frames = 0;
  std::string depth_frame_id, rgb_frame_id;
  CameraCalibration depth_calibration, rgb_calibration;  // width 0: none, the device's intrinsics
  double retry_interval = 1.0, max_retry_interval = 8.0, frame_timeout = 5.0;
};

/// The parameters under `private_nh`; `errors` gets each bad one, and what is used instead.
inline CaptureParameters readCaptureParameters(const ros::NodeHandle& private_nh, std::vector<std::string>* errors)
{
  CaptureParameters p;
  const ros::NodeHandle& pnh = private_nh;
  std::string depth_mode, color_mode, depth_calibration, rgb_calibration, error;
  pnh.param<std::string>("backend", p.backend, "openni2");
  pnh.param<std::string>("device", p.settings.device, "");
  pnh.param<std::string>("depth_mode", depth_mode, "640x480@30");
  pnh.param<std::string>("color_mode", color_mode, "640x480@30");
  pnh.param("depth_registration", p.settings.depth_registration, false);
  pnh.param("skip_frames", p.skip_frames, 0);
  pnh.param("loop", p.settings.loop, true);
  pnh.param("playback_speed", p.settings.playback_speed, 1.0);
  pnh.param<std::string>("depth_camera_info_url", depth_calibration, "");
  pnh.param<std::string>("rgb_camera_info_url", rgb_calibration, "");
  pnh.param<std::string>("depth_frame_id", p.depth_frame_id, "camera_depth_optical_frame");
  pnh.param<std::string>("rgb_frame_id", p.rgb_frame_id, "camera_rgb_optical_frame");
  pnh.param("retry_interval", p.retry_interval, 1.0);
  pnh.param("max_retry_interval", p.max_retry_interval, 8.0);
  pnh.param("frame_timeout", p.frame_timeout, 5.0);
  if (!parseCaptureMode(depth_mode, &p.settings.depth_mode, &error) || !parseCaptureMode(color_mode, &p.settings.color_mode, &error))
    errors->push_back(error + ": using 640x480@30");
  if (p.skip_frames < 0)
  {
    errors->push_back("~skip_frames must be >= 0, got " + std::to_string(p.skip_frames) + ": using 0");
    p.skip_frames = 0;
  }
  if (!(p.retry_interval > 0.0))
  {
    errors->push_back("~retry_interval must be > 0 s: using 1");
    p.retry_interval = 1.0;
  }
  p.max_retry_interval = std::max(p.max_retry_interval, p.retry_interval);
  if (!(p.settings.playback_speed >= 0.0))
  {
    errors->push_back("~playback_speed must be >= 0 (0 = as fast as possible): using 1");
    p.settings.playback_speed = 1.0;
  }
  const std::string& device = p.settings.device;
  p.live = device.size() < 4 || device.compare(device.size() - 4, 4, ".oni") != 0;
  if (!depth_calibration.empty() && !readCameraCalibration(depth_calibration, &p.depth_calibration, &error))
    errors->push_back(error + ": using the device's depth intrinsics");
  if (!rgb_calibration.empty() && !readCameraCalibration(rgb_calibration, &p.rgb_calibration, &error))
    errors->push_back(error + ": using the device's color intrinsics");
  return p;
}

/// Device time on the host's clock: the offset is the smallest delay seen, so stamps keep the
/// device's spacing; a jump of the device clock (a recording looping) starts it again. ROS-free.
class DeviceClock
{
public:
  /// The host time (s) of a frame at `device` seconds that arrives at `now`.
  double toHost(double device, double now)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double delay = now - (device + offset_);
    if (!valid_ || delay < 0.0 || delay > 0.5)
    {
      offset_ = now - device;
      valid_ = true;
    }
    return device + offset_;
  }

private:
  std::mutex mutex_;
  double offset_ = 0;
  bool valid_ = false;
};
}  // namespace kinect_mapping
