// The camera driver: an RGB-D camera through OpenNI2 or libfreenect, or an .oni recording, on the
// topics of openni2_launch's driver. Streams run only while someone listens. The device is opened
// on a timer of its own callback queue with back-off, so neither onInit nor the manager's threads
// wait for USB; a device that goes away is closed and opened again. /diagnostics says ERROR while
// no device is open.
#include <algorithm>
#include <atomic>
#include <cstring>
#include <memory>
#include <mutex>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <kinect_mapping/capture_device.h>
#include <kinect_mapping/ros/image_conversions.h>

#include <kinect_mapping/ros/simulated_frame_messages.h>
#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
class CaptureNodelet : public nodelet::Nodelet
{
public:
  ~CaptureNodelet() override
  {
    diagnostics_.reset();
    timer_.stop();
    if (spinner_) spinner_->stop();
    std::lock_guard<std::mutex> lock(mutex_);
    device_.reset();
  }

private:
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::string depth_mode, color_mode, depth_calibration, rgb_calibration;
    pnh.param<std::string>("backend", backend_, "openni2");
    pnh.param<std::string>("device", settings_.device, "");
    pnh.param<std::string>("depth_mode", depth_mode, "640x480@30");
    pnh.param<std::string>("color_mode", color_mode, "640x480@30");
    pnh.param("depth_registration", settings_.depth_registration, false);
    pnh.param("skip_frames", skip_frames_, 0);
    pnh.param("loop", settings_.loop, true);
    pnh.param("playback_speed", settings_.playback_speed, 1.0);
    pnh.param<std::string>("depth_camera_info_url", depth_calibration, "");
    pnh.param<std::string>("rgb_camera_info_url", rgb_calibration, "");
    pnh.param<std::string>("depth_frame_id", depth_frame_id_, "camera_depth_optical_frame");
    pnh.param<std::string>("rgb_frame_id", rgb_frame_id_, "camera_rgb_optical_frame");
    pnh.param("retry_interval", retry_interval_, 1.0);
    pnh.param("max_retry_interval", max_retry_interval_, 8.0);
    pnh.param("frame_timeout", frame_timeout_, 5.0);
    std::string error;
    if (!parseCaptureMode(depth_mode, &settings_.depth_mode, &error) || !parseCaptureMode(color_mode, &settings_.color_mode, &error))
      NODELET_ERROR("%s: using 640x480@30", error.c_str());
    if (skip_frames_ < 0)
    {
      NODELET_ERROR("~skip_frames must be >= 0, got %d: using 0", skip_frames_);
      skip_frames_ = 0;
    }
    if (!(retry_interval_ > 0.0))
    {
      NODELET_ERROR("~retry_interval must be > 0 s: using 1");
      retry_interval_ = 1.0;
    }
    max_retry_interval_ = std::max(max_retry_interval_, retry_interval_);
    if (!(settings_.playback_speed >= 0.0))
    {
      NODELET_ERROR("~playback_speed must be >= 0 (0 = as fast as possible): using 1");
      settings_.playback_speed = 1.0;
    }
    live_ = settings_.device.size() < 4 || settings_.device.compare(settings_.device.size() - 4, 4, ".oni") != 0;
    if (!depth_calibration.empty() && !readCameraCalibration(depth_calibration, &depth_calibration_, &error))
      NODELET_ERROR("%s: using the device's depth intrinsics", error.c_str());
    if (!rgb_calibration.empty() && !readCameraCalibration(rgb_calibration, &rgb_calibration_, &error))
      NODELET_ERROR("%s: using the device's color intrinsics", error.c_str());
    backoff_ = retry_interval_;

    std::lock_guard<std::mutex> lock(mutex_);
    const auto connect = boost::bind(&CaptureNodelet::connectCallback, this);
    // Namespaces of their own, so that a launch file can remap depth to depth_registered as openni2_launch does.
    ros::NodeHandle depth_nh(nh, "depth"), rgb_nh(nh, "rgb");
    depth_pub_ = depth_nh.advertise<sensor_msgs::Image>("image_raw", 2, connect, connect);
    depth_info_pub_ = depth_nh.advertise<sensor_msgs::CameraInfo>("camera_info", 2, connect, connect);
    color_pub_ = rgb_nh.advertise<sensor_msgs::Image>("image_raw", 2, connect, connect);
    color_info_pub_ = rgb_nh.advertise<sensor_msgs::CameraInfo>("camera_info", 2, connect, connect);
    ros::NodeHandle device_nh(pnh);
    device_nh.setCallbackQueue(&device_queue_);
    timer_ = device_nh.createWallTimer(ros::WallDuration(0.1), &CaptureNodelet::poll, this);
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &device_queue_);
    spinner_->start();

    depth_output_.setTopic(depth_pub_.getTopic());
    color_output_.setTopic(color_pub_.getTopic());
    depth_output_.watch(false);
    color_output_.watch(false);
    const std::string hardware_id = settings_.device.empty() ? backend_ + ": the first device" : settings_.device;
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), hardware_id);
    diagnostics_->add("device", [this](DiagnosticStatus& status) { reportDevice(status); });
  }

  // ERROR without a device; with one, the rate of the depth images (of the color ones when only
  // they are wanted), WARN when they stop.
  void reportDevice(DiagnosticStatus& status) const
  {
    const bool color_only = !depth_output_.active() && color_output_.active();
    (color_only ? color_output_ : depth_output_).report(status);
    status.add(color_only ? "depth_output_rate" : "color_output_rate",
               formatSeconds((color_only ? depth_output_ : color_output_).rate()));
    std::lock_guard<std::mutex> lock(state_mutex_);
    if (device_description_.empty())
      status.summary(DiagnosticStatus::ERROR, open_error_.empty() ? "opening the device" : "no device: " + open_error_);
    status.add("backend", backend_);
    status.add("device", device_description_.empty() ? "none" : device_description_);
    if (!open_error_.empty()) status.add("last_error", open_error_);
  }

  // Which streams the diagnostics watch, and the device they name; mutex_ held.
  void updateState(bool depth, bool color)
  {
    depth_output_.watch(depth);
    color_output_.watch(color);
    std::lock_guard<std::mutex> lock(state_mutex_);
    device_description_ = device_ ? device_->description() : "";
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    updateStreams();
  }

  // Runs the streams that have listeners; mutex_ held.
  void updateStreams()
  {
    if (!device_) return;
    const bool depth = depth_pub_.getNumSubscribers() + depth_info_pub_.getNumSubscribers() > 0;
    const bool color = color_pub_.getNumSubscribers() + color_info_pub_.getNumSubscribers() > 0;
    if (depth || color) last_frame_ = ros::WallTime::now().toSec();  // the timeout counts from the start
    std::string error;
    if (!device_->setStreams(depth, color, &error)) NODELET_ERROR_THROTTLE(10, "%s", error.c_str());
    streaming_ = depth || color;
    updateState(depth, color);
  }

  // On the device queue: open with back-off, and close a device that has gone.
  void poll(const ros::WallTimerEvent&)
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
        else if (live_ && streaming_ && now - last_frame_ > frame_timeout_)
          reason = "no frames for " + std::to_string(frame_timeout_) + " s";
        if (reason.empty()) return;
        gone = std::move(device_);
        updateState(false, false);
      }
    }
    if (gone)
    {
      NODELET_WARN("%s: %s; opening it again", gone->description().c_str(), reason.c_str());
      {
        std::lock_guard<std::mutex> lock(state_mutex_);
        open_error_ = gone->description() + ": " + reason;
      }
      gone.reset();
      backoff_ = retry_interval_;
      next_attempt_ = now + retry_interval_;
      return;
    }
    if (now < next_attempt_) return;
    std::string error;
    std::unique_ptr<CaptureDevice> device = makeCaptureDevice(backend_, &error);
    if (device)
    {
      device->setFrameCallback([this](const CaptureFrame& frame) { publish(frame); });
      if (!device->open(settings_, &error)) device.reset();
    }
    if (!device)
    {
      // One message per cause, repeated only every 30 s while it lasts.
      if (error != last_error_ || now - last_error_time_ > 30.0)
      {
        const std::string what = settings_.device.empty() ? "the first device" : "'" + settings_.device + "'";
        NODELET_ERROR("Cannot open %s with backend %s (trying again, backing off to every %.1f s): %s", what.c_str(),
                      backend_.c_str(), max_retry_interval_, error.c_str());
        last_error_ = error;
        last_error_time_ = now;
      }
      {
        std::lock_guard<std::mutex> lock(state_mutex_);
        open_error_ = error;
      }
      next_attempt_ = now + backoff_;
      backoff_ = std::min(2.0 * backoff_, max_retry_interval_);
      return;
    }
    NODELET_INFO("Opened %s", device->description().c_str());
    last_error_.clear();
    {
      std::lock_guard<std::mutex> lock(state_mutex_);
      open_error_.clear();
    }
    backoff_ = retry_interval_;
    std::lock_guard<std::mutex> lock(mutex_);
    device_ = std::move(device);
    updateStreams();
  }

  // On the backend's threads.
  void publish(const CaptureFrame& frame)
  {
    last_frame_ = ros::WallTime::now().toSec();
    const bool depth = frame.kind == FrameKind::Depth;
    if (skip_frames_ > 0 && (depth ? depth_count_ : color_count_)++ % (skip_frames_ + 1) != 0) return;
    std_msgs::Header header;
    header.stamp = stampOf(frame.device_time_us);
    header.frame_id = depth && !frame.registered ? depth_frame_id_ : rgb_frame_id_;
    const sensor_msgs::ImagePtr image =
        toImageMessage(header, depth ? sensor_msgs::image_encodings::TYPE_16UC1 : sensor_msgs::image_encodings::RGB8,
                       frame.width, frame.height, frame.data, frame.step);
    (depth ? depth_info_pub_ : color_info_pub_).publish(cameraInfo(frame, header));
    (depth ? depth_pub_ : color_pub_).publish(image);
    (depth ? depth_output_ : color_output_).received();
  }

  // The calibration file's camera_info (scaled to this resolution), or the device's intrinsics.
  sensor_msgs::CameraInfoPtr cameraInfo(const CaptureFrame& frame, const std_msgs::Header& header) const
  {
    const CameraCalibration& file = frame.kind == FrameKind::Depth && !frame.registered ? depth_calibration_ : rgb_calibration_;
    CameraCalibration c;
    if (file.width > 0 && scaleCalibration(file, frame.width, frame.height, &c))
    {
      auto info = boost::make_shared<sensor_msgs::CameraInfo>();
      info->header = header;
      info->width = c.width;
      info->height = c.height;
      info->distortion_model = c.distortion_model;
      info->D = c.D;
      std::copy(c.K.begin(), c.K.end(), info->K.begin());
      std::copy(c.R.begin(), c.R.end(), info->R.begin());
      std::copy(c.P.begin(), c.P.end(), info->P.begin());
      return info;
    }
    if (file.width > 0)
      NODELET_WARN_THROTTLE(60, "The calibration is for %dx%d, not %dx%d: using the device's intrinsics", file.width,
                            file.height, frame.width, frame.height);
    const StreamIntrinsics& k = frame.intrinsics;
    return toCameraInfo(CameraIntrinsics{frame.width, frame.height, k.fx, k.fy, k.cx, k.cy}, header);
  }

  // Device time on the ROS clock: the offset is the smallest delay seen, so stamps keep the
  // device's spacing; a jump of the device clock (a recording looping) starts it again.
  ros::Time stampOf(uint64_t device_us)
  {
    const double now = ros::Time::now().toSec(), device = device_us * 1e-6;
    std::lock_guard<std::mutex> lock(stamp_mutex_);
    const double delay = now - (device + clock_offset_);
    if (!clock_valid_ || delay < 0.0 || delay > 0.5)
    {
      clock_offset_ = now - device;
      clock_valid_ = true;
    }
    return microsecondStamp(device + clock_offset_);
  }

  std::string backend_;
  CaptureSettings settings_;
  bool live_ = true;
  int skip_frames_ = 0;
  std::string depth_frame_id_, rgb_frame_id_;
  CameraCalibration depth_calibration_, rgb_calibration_;
  double retry_interval_ = 1.0, max_retry_interval_ = 8.0, frame_timeout_ = 5.0;

  // Before the device and the timer, whose callbacks use them.
  RateMonitor depth_output_{"output", "depth image"}, color_output_{"output", "color image"};
  mutable std::mutex state_mutex_;  // device_description_, open_error_: read by the diagnostics
  std::string device_description_, open_error_;

  std::mutex mutex_;  // device_, streaming_, the publishers' subscriber counts
  std::unique_ptr<CaptureDevice> device_;
  bool streaming_ = false;
  ros::Publisher depth_pub_, depth_info_pub_, color_pub_, color_info_pub_;

  ros::CallbackQueue device_queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::WallTimer timer_;
  double next_attempt_ = 0, backoff_ = 1.0, last_error_time_ = 0;
  std::string last_error_;

  std::atomic<double> last_frame_{0};
  std::atomic<uint64_t> depth_count_{0}, color_count_{0};
  std::mutex stamp_mutex_;
  double clock_offset_ = 0;
  bool clock_valid_ = false;
  std::unique_ptr<NodeletDiagnostics> diagnostics_;  // reset first, in the destructor
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::CaptureNodelet, nodelet::Nodelet)
