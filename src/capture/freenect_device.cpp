// The libfreenect backend: a Kinect v1 with Debian's libfreenect alone (its OpenNI2 driver is not
// packaged). libfreenect is not thread-safe, so one thread owns the context: it runs the USB
// events, starts and stops the streams asked for, and calls the frame callbacks.
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>

#include <libfreenect.h>

#include "capture_backends.h"

namespace kinect_mapping
{
namespace
{
uint64_t steadyMicroseconds()
{
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

class FreenectDevice : public CaptureDevice
{
public:
  ~FreenectDevice() override { close(); }

  std::vector<CaptureDeviceInfo> list(std::string* error) override
  {
    std::vector<CaptureDeviceInfo> devices;
    freenect_context* context = nullptr;
    if (freenect_init(&context, nullptr) < 0)
    {
      *error = std::string("libfreenect could not initialize libusb: ") + kFreenectHint;
      return devices;
    }
    freenect_set_log_level(context, FREENECT_LOG_FATAL);
    freenect_device_attributes* attributes = nullptr;
    if (freenect_list_device_attributes(context, &attributes) > 0)
      for (auto* a = attributes; a; a = a->next)
        devices.push_back({a->camera_serial ? a->camera_serial : "", "Microsoft", "Kinect v1"});
    freenect_free_device_attributes(attributes);
    freenect_shutdown(context);
    if (devices.empty()) *error = std::string("libfreenect found no Kinect v1: ") + kFreenectHint;
    return devices;
  }

  bool open(const CaptureSettings& settings, std::string* error) override
  {
    close();
    if (settings.device.size() >= 4 && settings.device.compare(settings.device.size() - 4, 4, ".oni") == 0)
    {
      *error = "the libfreenect backend plays no .oni recordings: use backend openni2";
      return false;
    }
    // The Kinect v1's modes through libfreenect: depth only at VGA, color at VGA or SXGA.
    const CaptureMode vga{640, 480, 30}, sxga{1280, 1024, 10};
    auto same = [](const CaptureMode& a, const CaptureMode& b) { return a.width == b.width && a.height == b.height && a.fps == b.fps; };
    if (!same(settings.depth_mode, vga))
    {
      *error = "unsupported depth mode " + toString(settings.depth_mode) + " for a Kinect v1 through libfreenect; it offers " + toString(vga);
      return false;
    }
    if (!same(settings.color_mode, vga) && !same(settings.color_mode, sxga))
    {
      *error = "unsupported color mode " + toString(settings.color_mode) + " for a Kinect v1 through libfreenect; it offers " +
               toString(vga) + ", " + toString(sxga);
      return false;
    }
    if (freenect_init(&context_, nullptr) < 0)
    {
      context_ = nullptr;
      *error = std::string("libfreenect could not initialize libusb: ") + kFreenectHint;
      return false;
    }
    freenect_set_log_level(context_, FREENECT_LOG_ERROR);
    freenect_select_subdevices(context_, FREENECT_DEVICE_CAMERA);
    const int count = freenect_num_devices(context_);
    int status = -1;
    const std::string& wanted = settings.device;
    if (count <= 0)
      *error = std::string("libfreenect found no Kinect v1: ") + kFreenectHint;
    else if (wanted.empty() || wanted[0] == '#')
    {
      const int index = wanted.empty() ? 1 : std::atoi(wanted.c_str() + 1);
      if (index < 1 || index > count)
        *error = "device '" + wanted + "': there are " + std::to_string(count) + " Kinects";
      else if ((status = freenect_open_device(context_, &device_, index - 1)) < 0)
        *error = "libfreenect could not open Kinect #" + std::to_string(index) + ": " + kFreenectHint;
    }
    else if ((status = freenect_open_device_by_camera_serial(context_, &device_, wanted.c_str())) < 0)
      *error = "libfreenect could not open the Kinect with serial '" + wanted + "'";
    if (status < 0)
    {
      device_ = nullptr;
      close();
      return false;
    }

    registered_ = settings.depth_registration;
    const freenect_frame_mode depth = freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, registered_ ? FREENECT_DEPTH_REGISTERED : FREENECT_DEPTH_MM);
    const freenect_frame_mode color = freenect_find_video_mode(
        settings.color_mode.width == 640 ? FREENECT_RESOLUTION_MEDIUM : FREENECT_RESOLUTION_HIGH, FREENECT_VIDEO_RGB);
    if (!depth.is_valid || !color.is_valid || freenect_set_depth_mode(device_, depth) < 0 ||
        freenect_set_video_mode(device_, color) < 0)
    {
      *error = "the Kinect refused mode depth " + toString(settings.depth_mode) + ", color " + toString(settings.color_mode);
      close();
      return false;
    }
    freenect_set_flag(device_, FREENECT_MIRROR_DEPTH, FREENECT_OFF);
    freenect_set_flag(device_, FREENECT_MIRROR_VIDEO, FREENECT_OFF);
    depth_size_ = {depth.width, depth.height};
    color_size_ = {color.width, color.height};
    freenect_set_user(device_, this);
    freenect_set_depth_callback(device_, &FreenectDevice::depthCallback);
    freenect_set_video_callback(device_, &FreenectDevice::colorCallback);
    description_ = "Microsoft Kinect v1 (libfreenect " + (wanted.empty() ? std::string("#1") : wanted) + "), depth " +
                   toString(vga) + ", color " + toString(settings.color_mode) +
                   (registered_ ? ", depth registered to color" : ", registration off");
    lost_ = false;
    running_ = true;
    thread_ = std::thread(&FreenectDevice::run, this);
    return true;
  }

  bool isOpen() const override { return device_ != nullptr; }

  bool setStreams(bool depth, bool color, std::string*) override
  {
    want_depth_ = depth;
    want_color_ = color;
    return true;
  }

  void close() override
  {
    running_ = false;
    if (thread_.joinable()) thread_.join();
    if (device_) freenect_close_device(device_);
    if (context_) freenect_shutdown(context_);
    device_ = nullptr;
    context_ = nullptr;
    want_depth_ = want_color_ = false;
  }

  bool lost() const override { return lost_; }
  std::string description() const override { return description_; }

private:
  struct Size
  {
    int width = 0, height = 0;
  };

  void run()
  {
    bool depth_on = false, color_on = false;
    while (running_)
    {
      if (want_depth_ != depth_on)
        depth_on = (want_depth_ ? freenect_start_depth(device_) : freenect_stop_depth(device_)) >= 0 ? bool(want_depth_) : depth_on;
      if (want_color_ != color_on)
        color_on = (want_color_ ? freenect_start_video(device_) : freenect_stop_video(device_)) >= 0 ? bool(want_color_) : color_on;
      timeval timeout{0, 100000};
      if (freenect_process_events_timeout(context_, &timeout) < 0)
      {
        // libusb reports the Kinect gone (unplugged, power lost).
        lost_ = true;
        break;
      }
    }
    if (depth_on) freenect_stop_depth(device_);
    if (color_on) freenect_stop_video(device_);
  }

  static void depthCallback(freenect_device* device, void* data, uint32_t timestamp)
  {
    auto* self = static_cast<FreenectDevice*>(freenect_get_user(device));
    self->deliver(FrameKind::Depth, self->depth_size_, 2, data, timestamp);
  }

  static void colorCallback(freenect_device* device, void* data, uint32_t timestamp)
  {
    auto* self = static_cast<FreenectDevice*>(freenect_get_user(device));
    self->deliver(FrameKind::Color, self->color_size_, 3, data, timestamp);
  }

  void deliver(FrameKind kind, Size size, int bytes_per_pixel, const void* data, uint32_t)
  {
    if (!callback_) return;
    CaptureFrame frame;
    frame.kind = kind;
    frame.width = size.width;
    frame.height = size.height;
    frame.step = size.width * bytes_per_pixel;
    frame.data = static_cast<const uint8_t*>(data);
    // The camera's 32-bit counter wraps every minute or so: the host clock is steadier.
    frame.device_time_us = steadyMicroseconds();
    frame.index = kind == FrameKind::Depth ? depth_index_++ : color_index_++;
    frame.registered = kind == FrameKind::Depth && registered_;
    frame.intrinsics = defaultIntrinsics(kind, size.width, size.height, registered_);
    callback_(frame);
  }

  freenect_context* context_ = nullptr;
  freenect_device* device_ = nullptr;
  std::thread thread_;
  std::atomic<bool> running_{false}, lost_{false}, want_depth_{false}, want_color_{false};
  bool registered_ = false;
  Size depth_size_, color_size_;
  uint64_t depth_index_ = 0, color_index_ = 0;
  std::string description_;
};
}  // namespace

std::unique_ptr<CaptureDevice> makeFreenectDevice() { return std::make_unique<FreenectDevice>(); }
}  // namespace kinect_mapping
