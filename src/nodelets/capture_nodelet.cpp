// The camera driver: an RGB-D camera through OpenNI2 or libfreenect, or an .oni recording, on the
// topics of openni2_launch's driver. Streams run only while someone listens. The device is opened
// on a timer of its own callback queue with back-off, so neither onInit nor the manager's threads
// wait for USB; a device that goes away is closed and opened again (capture_supervisor.h).
// /diagnostics says ERROR while no device is open.
#include <atomic>
#include <memory>
#include <mutex>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <kinect_mapping/ros/calibration_messages.h>
#include <kinect_mapping/ros/image_conversions.h>
#include <kinect_mapping/ros/simulated_frame_messages.h>

#include "capture_parameters.h"
#include "capture_supervisor.h"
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
    if (supervisor_) supervisor_->close();
  }

private:
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::vector<std::string> errors;
    p_ = readCaptureParameters(pnh, &errors);
    for (const std::string& error : errors) NODELET_ERROR("%s", error.c_str());
    supervisor_ = std::make_unique<CaptureSupervisor>(
        p_, [this](const CaptureFrame& frame) { publish(frame); },
        [this](ros::console::levels::Level level, const std::string& text) {
          if (level == ros::console::levels::Error) NODELET_ERROR("%s", text.c_str());
          else if (level == ros::console::levels::Warn) NODELET_WARN("%s", text.c_str());
          else NODELET_INFO("%s", text.c_str());
        });

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&CaptureNodelet::connectCallback, this);
    // Namespaces of their own, so that a launch file can remap depth to depth_registered as openni2_launch does.
    ros::NodeHandle depth_nh(nh, "depth"), rgb_nh(nh, "rgb");
    depth_pub_ = depth_nh.advertise<sensor_msgs::Image>("image_raw", 2, connect, connect);
    depth_info_pub_ = depth_nh.advertise<sensor_msgs::CameraInfo>("camera_info", 2, connect, connect);
    color_pub_ = rgb_nh.advertise<sensor_msgs::Image>("image_raw", 2, connect, connect);
    color_info_pub_ = rgb_nh.advertise<sensor_msgs::CameraInfo>("camera_info", 2, connect, connect);
    ros::NodeHandle device_nh(pnh);
    device_nh.setCallbackQueue(&device_queue_);
    timer_ = device_nh.createWallTimer(ros::WallDuration(0.1), [this](const ros::WallTimerEvent&) { supervisor_->poll(); });
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &device_queue_);
    spinner_->start();

    supervisor_->output(true).setTopic(depth_pub_.getTopic());
    supervisor_->output(false).setTopic(color_pub_.getTopic());
    const std::string hardware_id = p_.settings.device.empty() ? p_.backend + ": the first device" : p_.settings.device;
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), hardware_id);
    diagnostics_->add("device", [this](DiagnosticStatus& status) { supervisor_->report(status); });
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    supervisor_->want(depth_pub_.getNumSubscribers() + depth_info_pub_.getNumSubscribers() > 0,
                      color_pub_.getNumSubscribers() + color_info_pub_.getNumSubscribers() > 0);
  }

  // On the backend's threads.
  void publish(const CaptureFrame& frame)
  {
    supervisor_->frameArrived();
    const bool depth = frame.kind == FrameKind::Depth;
    if (p_.skip_frames > 0 && (depth ? depth_count_ : color_count_)++ % (p_.skip_frames + 1) != 0) return;
    std_msgs::Header header;
    header.stamp = microsecondStamp(clock_.toHost(frame.device_time_us * 1e-6, ros::Time::now().toSec()));
    header.frame_id = depth && !frame.registered ? p_.depth_frame_id : p_.rgb_frame_id;
    const sensor_msgs::ImagePtr image =
        toImageMessage(header, depth ? sensor_msgs::image_encodings::TYPE_16UC1 : sensor_msgs::image_encodings::RGB8,
                       frame.width, frame.height, frame.data, frame.step);
    (depth ? depth_info_pub_ : color_info_pub_).publish(cameraInfo(frame, header));
    (depth ? depth_pub_ : color_pub_).publish(image);
    supervisor_->output(depth).received();
  }

  // The calibration file's camera_info (scaled to this resolution), or the device's intrinsics.
  sensor_msgs::CameraInfoPtr cameraInfo(const CaptureFrame& frame, const std_msgs::Header& header) const
  {
    const bool depth_camera = frame.kind == FrameKind::Depth && !frame.registered;
    const CameraCalibration& file = depth_camera ? p_.depth_calibration : p_.rgb_calibration;
    CameraCalibration scaled;
    if (file.width > 0 && scaleCalibration(file, frame.width, frame.height, &scaled)) return toCameraInfo(scaled, header);
    if (file.width > 0)
      NODELET_WARN_THROTTLE(60, "The calibration is for %dx%d, not %dx%d: using the device's intrinsics", file.width,
                            file.height, frame.width, frame.height);
    const StreamIntrinsics& k = frame.intrinsics;
    return toCameraInfo(CameraIntrinsics{frame.width, frame.height, k.fx, k.fy, k.cx, k.cy}, header);
  }

  CaptureParameters p_;
  std::mutex connect_mutex_;  // the publishers' subscriber counts, as the streams wanted
  ros::Publisher depth_pub_, depth_info_pub_, color_pub_, color_info_pub_;
  DeviceClock clock_;
  std::atomic<uint64_t> depth_count_{0}, color_count_{0};
  // After the publishers and the clock: the device's frames use them.
  std::unique_ptr<CaptureSupervisor> supervisor_;
  ros::CallbackQueue device_queue_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::WallTimer timer_;
  std::unique_ptr<NodeletDiagnostics> diagnostics_;  // reset first, in the destructor
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::CaptureNodelet, nodelet::Nodelet)
