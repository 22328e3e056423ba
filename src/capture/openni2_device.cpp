// The OpenNI2 backend: PrimeSense / Xtion devices through OpenNI2's PS1080 driver, any other
// device with an OpenNI2 driver in OpenNI2's driver directory, and .oni recordings (its OniFile
// driver).
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <thread>

#include <OpenNI.h>

#include "capture_backends.h"

namespace kinect_mapping
{
namespace
{
std::string extendedError()
{
  const char* text = openni::OpenNI::getExtendedError();
  return text && *text ? std::string(" (OpenNI2: ") + text + ")" : std::string();
}

bool endsWith(const std::string& text, const std::string& suffix)
{
  return text.size() >= suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// OpenNI2's OniFile driver trusts what it reads; refuse what is not a recording before it sees it.
bool checkRecording(const std::string& path, std::string* error)
{
  std::ifstream file(path, std::ios::binary);
  if (!file)
  {
    *error = "cannot open the recording '" + path + "' (no such file, or not readable)";
    return false;
  }
  char magic[4] = {};
  file.read(magic, sizeof(magic));
  if (file.gcount() != sizeof(magic) || std::memcmp(magic, "NI10", 4) != 0)
  {
    *error = "'" + path + "' is not an OpenNI2 recording (no NI10 header)";
    return false;
  }
  return true;
}

// Every OpenNI2 call of the process runs on this one thread, which never ends. OpenNI2 keeps an
// error buffer per calling thread, and whenever a new thread calls in it probes the earlier ones
// with pthread_kill(thread, 0) (XnErrorLogger.cpp), which crashes once one of them has exited and
// its stack is gone: nodelets' threads come and go, and so do OpenNI2's own per-stream threads
// that would call a frame listener. Its initialize and shutdown are not thread-safe either. So the
// thread also reads the frames (waitForAnyStream) and calls the frame callbacks.
class OpenNI2Thread
{
public:
  static OpenNI2Thread& instance()
  {
    static OpenNI2Thread* thread = new OpenNI2Thread;  // never destroyed: it outlives every device
    return *thread;
  }

  /// Runs `task` on the thread and returns its result.
  template <typename F>
  auto run(F task) -> decltype(task())
  {
    if (std::this_thread::get_id() == id_) return task();
    std::packaged_task<decltype(task())()> packaged(std::move(task));
    auto result = packaged.get_future();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      tasks_.push_back([&packaged] { packaged(); });
    }
    wake_.notify_one();
    return result.get();
  }

  /// On the thread: `read` is called whenever `stream` has a frame, until removeStream.
  void addStream(openni::VideoStream* stream, std::function<void()> read)
  {
    streams_.push_back(stream);
    readers_.push_back(std::move(read));
  }
  void removeStream(openni::VideoStream* stream)
  {
    for (size_t i = 0; i < streams_.size(); ++i)
      if (streams_[i] == stream)
      {
        streams_.erase(streams_.begin() + i);
        readers_.erase(readers_.begin() + i);
        return;
      }
  }

private:
  OpenNI2Thread()
  {
    std::thread thread(&OpenNI2Thread::loop, this);
    id_ = thread.get_id();
    thread.detach();
  }

  void loop()
  {
    for (;;)
    {
      std::deque<std::function<void()>> tasks;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        if (streams_.empty()) wake_.wait(lock, [this] { return !tasks_.empty(); });
        tasks.swap(tasks_);
      }
      for (auto& task : tasks) task();
      if (streams_.empty()) continue;
      int ready = -1;
      // A short wait, so that queued tasks do not wait for a frame.
      if (openni::OpenNI::waitForAnyStream(streams_.data(), static_cast<int>(streams_.size()), &ready, 10) ==
              openni::STATUS_OK &&
          ready >= 0 && ready < static_cast<int>(readers_.size()))
        readers_[ready]();
    }
  }

  std::thread::id id_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  std::vector<openni::VideoStream*> streams_;  // only touched on the thread
  std::vector<std::function<void()>> readers_;
};

// On the OpenNI2 thread; the process initializes OpenNI2 once and keeps it (its shutdown unloads
// the drivers, which for PS1080 means finding the USB devices again on every retry).
bool initializeOpenNI2(std::string* error);

// OpenNI2's disconnect event, registered once: registering a listener per device on every retry
// raced with OpenNI2 raising the event. Devices sign up here instead.
class DisconnectEvents : public openni::OpenNI::DeviceDisconnectedListener
{
public:
  using Handler = std::function<void(const std::string& uri)>;
  void add(const void* owner, Handler handler)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handlers_[owner] = std::move(handler);
  }
  void remove(const void* owner)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handlers_.erase(owner);
  }
  void onDeviceDisconnected(const openni::DeviceInfo* info) override
  {
    if (!info) return;
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& h : handlers_) h.second(info->getUri());
  }

private:
  std::mutex mutex_;
  std::map<const void*, Handler> handlers_;
};

// Never destroyed: OpenNI2 may raise the event while the process exits.
DisconnectEvents& disconnectEvents()
{
  static DisconnectEvents* events = new DisconnectEvents;
  return *events;
}

bool initializeOpenNI2(std::string* error)
{
  static bool initialized = false;
  if (initialized) return true;
  if (openni::OpenNI::initialize() != openni::STATUS_OK)
  {
    *error = "OpenNI2 did not initialize" + extendedError() +
             ": it loads its drivers from OpenNI2/Drivers beside libOpenNI2.so.0 (Debian: "
             "/usr/lib/x86_64-linux-gnu/OpenNI2/Drivers, from libopenni2-0) or from the [Drivers] Repository "
             "of /etc/openni2/OpenNI.ini";
    openni::OpenNI::shutdown();
    return false;
  }
  openni::OpenNI::addDeviceDisconnectedListener(&disconnectEvents());
  initialized = true;
  return true;
}

std::string modeList(const openni::SensorInfo& info, openni::PixelFormat format)
{
  std::string list;
  const auto& modes = info.getSupportedVideoModes();
  for (int i = 0; i < modes.getSize(); ++i)
    if (modes[i].getPixelFormat() == format)
    {
      const std::string mode = toString({modes[i].getResolutionX(), modes[i].getResolutionY(), modes[i].getFps()});
      if (list.find(mode) == std::string::npos) list += (list.empty() ? "" : ", ") + mode;
    }
  return list.empty() ? "none" : list;
}

class OpenNI2Device : public CaptureDevice
{
  struct Stream
  {
    FrameKind kind = FrameKind::Depth;
    openni::VideoStream stream;
    bool valid = false, running = false;
    StreamIntrinsics intrinsics;
    std::vector<uint16_t> converted;  // depth in 100 um units, converted to mm
  };

public:
  OpenNI2Device()
  {
    color_.kind = FrameKind::Color;
    disconnectEvents().add(this, [this](const std::string& uri) {
      std::lock_guard<std::mutex> lock(uri_mutex_);
      if (uri == uri_) lost_ = true;
    });
  }

  ~OpenNI2Device() override
  {
    disconnectEvents().remove(this);
    OpenNI2Thread::instance().run([this] { closeDevice(); });
  }

  std::vector<CaptureDeviceInfo> list(std::string* error) override
  {
    return OpenNI2Thread::instance().run([&] { return listDevices(error); });
  }

  bool open(const CaptureSettings& settings, std::string* error) override
  {
    return OpenNI2Thread::instance().run([&] {
      closeDevice();
      if (openDevice(settings, error)) return open_ = true;
      closeDevice();
      return false;
    });
  }

  bool isOpen() const override { return open_; }

  bool setStreams(bool depth, bool color, std::string* error) override
  {
    return OpenNI2Thread::instance().run([&] { return setStream(depth_, depth, error) && setStream(color_, color, error); });
  }

  void close() override
  {
    OpenNI2Thread::instance().run([this] { closeDevice(); });
  }

  bool lost() const override { return lost_; }
  std::string description() const override { return description_; }

private:
  // Everything below runs on the OpenNI2 thread.
  std::vector<CaptureDeviceInfo> listDevices(std::string* error)
  {
    std::vector<CaptureDeviceInfo> devices;
    if (!initializeOpenNI2(error)) return devices;
    openni::Array<openni::DeviceInfo> infos;
    openni::OpenNI::enumerateDevices(&infos);
    for (int i = 0; i < infos.getSize(); ++i)
      devices.push_back({infos[i].getUri(), infos[i].getVendor(), infos[i].getName()});
    if (devices.empty()) *error = std::string("OpenNI2 found no device: ") + kOpenNI2Hint;
    return devices;
  }

  bool openDevice(const CaptureSettings& settings, std::string* error)
  {
    if (!initializeOpenNI2(error)) return false;
    std::string uri;
    const bool file = endsWith(settings.device, ".oni");
    if (file)
    {
      if (!checkRecording(settings.device, error)) return false;
      uri = settings.device;
    }
    else if (!resolve(settings.device, &uri, error))
      return false;

    lost_ = false;
    {
      std::lock_guard<std::mutex> lock(uri_mutex_);
      uri_ = uri;
    }
    if (device_.open(uri.c_str()) != openni::STATUS_OK)
    {
      *error = (file ? "cannot play the recording '" : "cannot open the device '") + uri + "'" + extendedError();
      return false;
    }
    if (file)
    {
      // Speed and repeat are the player's; a recording keeps its modes and registration.
      if (openni::PlaybackControl* playback = device_.getPlaybackControl())
      {
        playback->setSpeed(static_cast<float>(settings.playback_speed));
        playback->setRepeatEnabled(settings.loop);
      }
    }
    else if (settings.depth_registration &&
             !device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR))
    {
      *error = "the device does not register depth to color: set depth_registration false";
      return false;
    }
    if (!createStream(depth_, openni::SENSOR_DEPTH, settings.depth_mode, file, error) ||
        !createStream(color_, openni::SENSOR_COLOR, settings.color_mode, file, error))
      return false;
    if (!depth_.valid && !color_.valid)
    {
      *error = "'" + uri + "' has neither a depth nor a color stream";
      return false;
    }
    registered_ = false;
    if (!file && depth_.valid && color_.valid)
    {
      const auto mode = settings.depth_registration ? openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR : openni::IMAGE_REGISTRATION_OFF;
      if (device_.setImageRegistrationMode(mode) != openni::STATUS_OK && settings.depth_registration)
      {
        *error = "the device refused depth-to-color registration" + extendedError();
        return false;
      }
      registered_ = settings.depth_registration;
    }
    else if (file)
      registered_ = device_.getImageRegistrationMode() == openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR;
    if (depth_.valid) depth_.intrinsics = intrinsicsOf(registered_ && color_.valid ? color_ : depth_, depth_);
    if (color_.valid) color_.intrinsics = intrinsicsOf(color_, color_);

    const openni::DeviceInfo& info = device_.getDeviceInfo();
    description_ = std::string(info.getVendor()) + " " + info.getName() + " (" + uri + ")";
    if (depth_.valid) description_ += ", depth " + modeOf(depth_);
    if (color_.valid) description_ += ", color " + modeOf(color_);
    description_ += registered_ ? ", depth registered to color" : ", registration off";
    return true;
  }

  void closeDevice()
  {
    open_ = false;
    for (Stream* s : {&depth_, &color_})
    {
      if (s->running)
      {
        OpenNI2Thread::instance().removeStream(&s->stream);
        s->stream.stop();
        s->running = false;
      }
      if (s->valid) s->stream.destroy();
      s->valid = false;
    }
    if (device_.isValid()) device_.close();
    std::lock_guard<std::mutex> lock(uri_mutex_);
    uri_.clear();
  }

  // "" = first, "#N" = N-th from 1, a URI, or else a serial number.
  bool resolve(const std::string& wanted, std::string* uri, std::string* error)
  {
    const std::vector<CaptureDeviceInfo> devices = listDevices(error);
    if (devices.empty()) return false;
    std::string known;
    for (const auto& d : devices) known += (known.empty() ? "" : ", ") + d.uri + " (" + d.vendor + " " + d.name + ")";
    if (wanted.empty())
    {
      *uri = devices.front().uri;
      return true;
    }
    if (wanted[0] == '#')
    {
      const int index = std::atoi(wanted.c_str() + 1);
      if (index < 1 || index > static_cast<int>(devices.size()))
      {
        *error = "device '" + wanted + "': there are " + std::to_string(devices.size()) + " devices: " + known;
        return false;
      }
      *uri = devices[index - 1].uri;
      return true;
    }
    for (const auto& d : devices)
      if (d.uri == wanted)
      {
        *uri = d.uri;
        return true;
      }
    for (const auto& d : devices)
    {
      openni::Device probe;
      if (probe.open(d.uri.c_str()) != openni::STATUS_OK) continue;
      char serial[ONI_MAX_STR] = {};
      int size = sizeof(serial);
      const bool match = probe.getProperty(ONI_DEVICE_PROPERTY_SERIAL_NUMBER, serial, &size) == openni::STATUS_OK &&
                         wanted == serial;
      probe.close();
      if (match)
      {
        *uri = d.uri;
        return true;
      }
    }
    *error = "no device with URI or serial '" + wanted + "'; connected: " + known;
    return false;
  }

  bool createStream(Stream& s, openni::SensorType type, const CaptureMode& wanted, bool file, std::string* error)
  {
    const char* name = type == openni::SENSOR_DEPTH ? "depth" : "color";
    s.valid = false;
    const openni::SensorInfo* info = device_.getSensorInfo(type);
    if (!info) return true;  // a device without this sensor; the other stream still works
    if (s.stream.create(device_, type) != openni::STATUS_OK)
    {
      *error = std::string("cannot create the ") + name + " stream" + extendedError();
      return false;
    }
    s.valid = true;
    if (file)
    {
      const openni::PixelFormat format = s.stream.getVideoMode().getPixelFormat();
      const bool ok = type == openni::SENSOR_DEPTH
                          ? format == openni::PIXEL_FORMAT_DEPTH_1_MM || format == openni::PIXEL_FORMAT_DEPTH_100_UM
                          : format == openni::PIXEL_FORMAT_RGB888;
      if (!ok)
      {
        *error = std::string("the recording's ") + name + " stream has pixel format " + std::to_string(format) +
                 " (supported: 1 mm or 100 um depth, RGB888 color)";
        return false;
      }
      return true;
    }
    const openni::PixelFormat format = type == openni::SENSOR_DEPTH ? openni::PIXEL_FORMAT_DEPTH_1_MM : openni::PIXEL_FORMAT_RGB888;
    const auto& modes = info->getSupportedVideoModes();
    for (int i = 0; i < modes.getSize(); ++i)
    {
      const openni::VideoMode& m = modes[i];
      if (m.getPixelFormat() != format || m.getResolutionX() != wanted.width || m.getResolutionY() != wanted.height ||
          m.getFps() != wanted.fps)
        continue;
      if (s.stream.setVideoMode(m) != openni::STATUS_OK)
      {
        *error = std::string("the device refused ") + name + " mode " + toString(wanted) + extendedError();
        return false;
      }
      // Mirroring is a display choice; the mapping chain needs the image as the camera sees it.
      if (s.stream.isPropertySupported(ONI_STREAM_PROPERTY_MIRRORING)) s.stream.setMirroringEnabled(false);
      return true;
    }
    *error = std::string("unsupported ") + name + " mode " + toString(wanted) + "; the device offers " +
             modeList(*info, format);
    return false;
  }

  // Intrinsics of `target`'s image from `optics`'s field of view (the color camera's for registered depth).
  static StreamIntrinsics intrinsicsOf(Stream& optics, Stream& target)
  {
    const openni::VideoMode mode = target.stream.getVideoMode();
    const int w = mode.getResolutionX(), h = mode.getResolutionY();
    const double hfov = optics.stream.getHorizontalFieldOfView(), vfov = optics.stream.getVerticalFieldOfView();
    if (!(hfov > 0.1 && hfov < 3.0 && vfov > 0.1 && vfov < 3.0))
      return defaultIntrinsics(target.kind, w, h, &optics != &target);
    StreamIntrinsics k;
    k.fx = w / (2.0 * std::tan(hfov / 2.0));
    k.fy = h / (2.0 * std::tan(vfov / 2.0));
    k.cx = w / 2.0 - 0.5;
    k.cy = h / 2.0 - 0.5;
    k.from_device = true;
    return k;
  }

  static std::string modeOf(Stream& s)
  {
    const openni::VideoMode m = s.stream.getVideoMode();
    return toString({m.getResolutionX(), m.getResolutionY(), m.getFps()});
  }

  bool setStream(Stream& s, bool wanted, std::string* error)
  {
    if (!s.valid || wanted == s.running) return true;
    if (wanted)
    {
      if (s.stream.start() != openni::STATUS_OK)
      {
        *error = std::string("cannot start the ") + (s.kind == FrameKind::Depth ? "depth" : "color") + " stream" +
                 extendedError();
        return false;
      }
      OpenNI2Thread::instance().addStream(&s.stream, [this, &s] { deliver(s); });
    }
    else
    {
      OpenNI2Thread::instance().removeStream(&s.stream);
      s.stream.stop();
    }
    s.running = wanted;
    return true;
  }

  void deliver(Stream& s)
  {
    openni::VideoFrameRef frame;
    if (s.stream.readFrame(&frame) != openni::STATUS_OK || !frame.isValid() || !callback_) return;
    CaptureFrame out;
    out.kind = s.kind;
    out.width = frame.getWidth();
    out.height = frame.getHeight();
    out.step = frame.getStrideInBytes();
    out.data = static_cast<const uint8_t*>(frame.getData());
    out.device_time_us = frame.getTimestamp();
    out.index = frame.getFrameIndex();
    out.intrinsics = s.intrinsics;
    out.registered = s.kind == FrameKind::Depth && registered_;
    const int bytes_per_pixel = s.kind == FrameKind::Depth ? 2 : 3;
    if (out.width <= 0 || out.height <= 0 || out.step < out.width * bytes_per_pixel ||
        frame.getDataSize() < out.step * out.height)
      return;
    if (s.kind == FrameKind::Depth && frame.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM)
    {
      s.converted.resize(static_cast<size_t>(out.width) * out.height);
      for (int v = 0; v < out.height; ++v)
      {
        const auto* row = reinterpret_cast<const uint16_t*>(out.data + static_cast<size_t>(v) * out.step);
        for (int u = 0; u < out.width; ++u) s.converted[static_cast<size_t>(v) * out.width + u] = (row[u] + 5) / 10;
      }
      out.data = reinterpret_cast<const uint8_t*>(s.converted.data());
      out.step = 2 * out.width;
    }
    callback_(out);
  }

  openni::Device device_;
  Stream depth_, color_;
  bool registered_ = false;
  std::string description_;
  std::atomic<bool> open_{false}, lost_{false};
  std::mutex uri_mutex_;  // OpenNI2 raises the disconnect event on its drivers' threads
  std::string uri_;
};
}  // namespace

std::unique_ptr<CaptureDevice> makeOpenNI2Device() { return std::make_unique<OpenNI2Device>(); }
}  // namespace kinect_mapping
