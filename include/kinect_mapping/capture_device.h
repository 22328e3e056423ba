#pragma once
/// An RGB-D camera as a source of depth (uint16 mm) and color (rgb8) frames, without ROS: the
/// device layer of the capture nodelet. Backends: OpenNI2 (PrimeSense / Xtion through its PS1080
/// driver, any device with an OpenNI2 driver, `.oni` recordings) and libfreenect (Kinect v1).
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kinect_mapping
{
/// A stream's resolution and frame rate.
struct CaptureMode
{
  int width = 640;
  int height = 480;
  int fps = 30;
};

/// Parses "WIDTHxHEIGHT@FPS" ("640x480@30", "320x240@60"); false with a reason otherwise.
bool parseCaptureMode(const std::string& text, CaptureMode* mode, std::string* error);
/// "640x480@30".
std::string toString(const CaptureMode& mode);

enum class FrameKind
{
  Depth,
  Color
};

/// Pinhole intrinsics of one stream, in pixels of that stream.
struct StreamIntrinsics
{
  double fx = 0, fy = 0, cx = 0, cy = 0;
  /// False when they are the camera model's defaults because the device reports no field of view.
  bool from_device = false;
};

/// Kinect v1 / Xtion defaults for a stream of this size: color (and depth registered to color)
/// f = 525 px at 640 wide, unregistered depth f = 575.8 px; the principal point at the centre.
StreamIntrinsics defaultIntrinsics(FrameKind kind, int width, int height, bool registered);

/// One frame, valid only during the frame callback.
struct CaptureFrame
{
  FrameKind kind = FrameKind::Depth;
  int width = 0, height = 0;
  int step = 0;                   ///< bytes per row
  const uint8_t* data = nullptr;  ///< uint16 mm, 0 = no reading (depth); rgb8 (color)
  uint64_t device_time_us = 0;    ///< the device's clock (a recording's clock for `.oni` files)
  uint64_t index = 0;             ///< the device's frame counter
  StreamIntrinsics intrinsics;
  bool registered = false;  ///< depth registered to the color camera
};

struct CaptureSettings
{
  /// "" = the first device, "#N" = the N-th (from 1), a device URI, a serial number, or a path
  /// ending in ".oni" (OpenNI2 only).
  std::string device;
  CaptureMode depth_mode;
  CaptureMode color_mode;
  bool depth_registration = false;
  /// `.oni` playback: start again at the end, and the speed as a ratio of the recording's
  /// (0 = as fast as frames can be read).
  bool loop = true;
  double playback_speed = 1.0;
};

struct CaptureDeviceInfo
{
  std::string uri, vendor, name;
};

class CaptureDevice
{
public:
  using FrameCallback = std::function<void(const CaptureFrame&)>;

  virtual ~CaptureDevice() = default;
  /// The devices this backend sees now; empty with a reason when there are none.
  virtual std::vector<CaptureDeviceInfo> list(std::string* error) = 0;
  /// Opens `settings.device` and sets its modes, mirroring off and the registration; false with
  /// a reason (no device, unsupported mode, unreadable file, ...) leaves the device closed.
  virtual bool open(const CaptureSettings& settings, std::string* error) = 0;
  virtual bool isOpen() const = 0;
  /// Runs exactly the streams asked for (a running stream is kept, an unwanted one stopped).
  virtual bool setStreams(bool depth, bool color, std::string* error) = 0;
  virtual void close() = 0;
  /// False once an open device has gone (unplugged, reported disconnected, USB errors): close
  /// it and open again.
  virtual bool lost() const = 0;
  /// "vendor name (uri), depth 640x480@30, color 640x480@30, registration off".
  virtual std::string description() const = 0;
  /// Set before open(); called on the backend's threads.
  void setFrameCallback(FrameCallback callback) { callback_ = std::move(callback); }

protected:
  FrameCallback callback_;
};

/// "openni2" or "libfreenect"; null with a reason for an unknown backend or one not built in.
std::unique_ptr<CaptureDevice> makeCaptureDevice(const std::string& backend, std::string* error);
/// The backends this build has.
std::vector<std::string> captureBackends();

/// A calibration file of ROS's camera_calibration (camera_info_manager's YAML).
struct CameraCalibration
{
  int width = 0, height = 0;
  std::string camera_name;
  std::string distortion_model = "plumb_bob";
  std::vector<double> D;
  std::array<double, 9> K{};
  std::array<double, 9> R{};
  std::array<double, 12> P{};
};

/// Reads a camera_calibration YAML file ("file://" prefix allowed); false with a reason.
bool readCameraCalibration(const std::string& path, CameraCalibration* calibration, std::string* error);
/// The calibration scaled to another resolution of the same aspect ratio; false if it differs.
bool scaleCalibration(const CameraCalibration& calibration, int width, int height, CameraCalibration* scaled);
}  // namespace kinect_mapping
