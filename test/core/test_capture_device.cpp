// The capture device layer without ROS: modes, calibration files, and the OpenNI2 backend through
// the real OpenNI2 library driving the fake Kinect driver (test/fixtures/fake_oni_driver): listing,
// opening by URI / index / serial, modes, registration, the pattern's pixels, unplugging and
// replugging, and an .oni recorded through OpenNI2's recorder and played back.
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>

#include <kinect_mapping/capture_device.h>

#ifdef FAKE_KINECT_OPENNI2_DIR
#include <OpenNI.h>

#include "../fixtures/fake_oni_driver/fake_kinect.h"
#endif

using namespace kinect_mapping;

TEST(CaptureMode, ParsesWidthHeightAndRate)
{
  CaptureMode mode;
  std::string error;
  ASSERT_TRUE(parseCaptureMode("320x240@60", &mode, &error)) << error;
  EXPECT_EQ(mode.width, 320);
  EXPECT_EQ(mode.height, 240);
  EXPECT_EQ(mode.fps, 60);
  EXPECT_EQ(toString(mode), "320x240@60");
  for (const char* bad : {"640x480", "640x480@", "x480@30", "640x480@30fps", "-640x480@30", "VGA"})
  {
    EXPECT_FALSE(parseCaptureMode(bad, &mode, &error)) << bad;
    EXPECT_NE(error.find("WIDTHxHEIGHT@FPS"), std::string::npos) << error;
  }
}

TEST(CaptureDefaults, KinectIntrinsicsScaleWithTheImage)
{
  const StreamIntrinsics color = defaultIntrinsics(FrameKind::Color, 640, 480, false);
  EXPECT_DOUBLE_EQ(color.fx, 525.0);
  EXPECT_DOUBLE_EQ(color.cx, 319.5);
  EXPECT_FALSE(color.from_device);
  EXPECT_NEAR(defaultIntrinsics(FrameKind::Depth, 640, 480, false).fx, 575.8, 0.1);
  EXPECT_DOUBLE_EQ(defaultIntrinsics(FrameKind::Depth, 640, 480, true).fx, 525.0);
  EXPECT_DOUBLE_EQ(defaultIntrinsics(FrameKind::Color, 320, 240, false).fx, 262.5);
}

TEST(CaptureBackends, UnknownBackendIsRefusedWithTheChoices)
{
  std::string error;
  EXPECT_EQ(makeCaptureDevice("kinect2", &error), nullptr);
  EXPECT_NE(error.find("openni2 | libfreenect"), std::string::npos) << error;
}

TEST(CameraCalibration, ReadsCameraCalibrationYamlAndScalesIt)
{
  const std::string path = "/tmp/test_capture_device_" + std::to_string(getpid()) + ".yaml";
  {
    std::ofstream file(path);
    file << "image_width: 640\nimage_height: 480\ncamera_name: rgb_A00364\n"
            "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [520.5, 0, 320.2, 0, 521.0, 240.8, 0, 0, 1]\n"
            "distortion_model: plumb_bob\n"
            "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.1, -0.2, 0, 0, 0]\n"
            "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
            "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [520.5, 0, 320.2, 0, 0, 521.0, 240.8, 0, 0, 0, 1, 0]\n";
  }
  CameraCalibration c;
  std::string error;
  ASSERT_TRUE(readCameraCalibration("file://" + path, &c, &error)) << error;
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.camera_name, "rgb_A00364");
  EXPECT_DOUBLE_EQ(c.K[0], 520.5);
  EXPECT_DOUBLE_EQ(c.K[5], 240.8);
  ASSERT_EQ(c.D.size(), 5u);
  EXPECT_DOUBLE_EQ(c.D[1], -0.2);
  CameraCalibration half;
  ASSERT_TRUE(scaleCalibration(c, 320, 240, &half));
  EXPECT_DOUBLE_EQ(half.K[0], 260.25);
  EXPECT_DOUBLE_EQ(half.P[6], 120.4);
  EXPECT_FALSE(scaleCalibration(c, 640, 360, &half)) << "another aspect ratio";

  { std::ofstream(path) << "image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1, 2]}\n"; }
  EXPECT_FALSE(readCameraCalibration(path, &c, &error));
  EXPECT_NE(error.find("camera_matrix"), std::string::npos) << error;
  { std::ofstream(path) << "image_width: [\n"; }
  EXPECT_FALSE(readCameraCalibration(path, &c, &error));
  std::remove(path.c_str());
  EXPECT_FALSE(readCameraCalibration(path, &c, &error));
  EXPECT_NE(error.find("cannot read"), std::string::npos) << error;
}

TEST(FreenectBackend, NoKinectGivesAReasonAndWhatToCheck)
{
  std::string error;
  auto device = makeCaptureDevice("libfreenect", &error);
  if (!device) GTEST_SKIP() << error;
  CaptureSettings settings;
  settings.device = "file.oni";
  EXPECT_FALSE(device->open(settings, &error));
  EXPECT_NE(error.find("use backend openni2"), std::string::npos) << error;
  settings.device = "";
  settings.depth_mode = {320, 240, 60};
  EXPECT_FALSE(device->open(settings, &error));
  EXPECT_NE(error.find("unsupported depth mode 320x240@60"), std::string::npos) << error;
  settings.depth_mode = {640, 480, 30};
  if (device->open(settings, &error)) GTEST_SKIP() << "a Kinect v1 is plugged in";
  EXPECT_NE(error.find("udev"), std::string::npos) << error;
  EXPECT_FALSE(device->isOpen());
}

#ifdef FAKE_KINECT_OPENNI2_DIR
namespace
{
// The last depth and color frames a device delivered, copied out of the callback.
class FrameLog
{
public:
  void attach(CaptureDevice& device)
  {
    device.setFrameCallback([this](const CaptureFrame& frame) {
      std::lock_guard<std::mutex> lock(mutex_);
      Copy& copy = frame.kind == FrameKind::Depth ? depth_ : color_;
      copy.frame = frame;
      copy.bytes.assign(frame.data, frame.data + static_cast<size_t>(frame.step) * frame.height);
      copy.frame.data = copy.bytes.data();
      ++copy.count;
      changed_.notify_all();
    });
  }

  /// Waits for `n` more frames of `kind`; false on timeout.
  bool waitFor(FrameKind kind, int n, double seconds)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const int target = copyOf(kind).count + n;
    return changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return copyOf(kind).count >= target; });
  }

  int count(FrameKind kind)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return copyOf(kind).count;
  }

  CaptureFrame last(FrameKind kind, std::vector<uint8_t>* bytes)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    *bytes = copyOf(kind).bytes;
    CaptureFrame frame = copyOf(kind).frame;
    frame.data = bytes->data();
    return frame;
  }

private:
  struct Copy
  {
    CaptureFrame frame;
    std::vector<uint8_t> bytes;
    int count = 0;
  };
  Copy& copyOf(FrameKind kind) { return kind == FrameKind::Depth ? depth_ : color_; }

  std::mutex mutex_;
  std::condition_variable changed_;
  Copy depth_, color_;
};

uint16_t depthAt(const CaptureFrame& f, int u, int v)
{
  return reinterpret_cast<const uint16_t*>(f.data + static_cast<size_t>(v) * f.step)[u];
}

const uint8_t* colorAt(const CaptureFrame& f, int u, int v) { return f.data + static_cast<size_t>(v) * f.step + 3 * u; }

// The fake pattern, unmirrored: depth = offset + u + v mm, color = (u % 256, v % 256, 128).
void expectPattern(const CaptureFrame& depth, const CaptureFrame& color, int offset)
{
  for (const auto& p : {std::make_pair(0, 0), std::make_pair(depth.width - 1, 0), std::make_pair(17, depth.height - 1)})
    EXPECT_EQ(depthAt(depth, p.first, p.second), offset + p.first + p.second) << "depth at " << p.first << "," << p.second;
  for (const auto& p : {std::make_pair(0, 0), std::make_pair(300, 7), std::make_pair(color.width - 1, color.height - 1)})
  {
    const uint8_t* rgb = colorAt(color, p.first, p.second);
    EXPECT_EQ(rgb[0], p.first % 256) << "red at " << p.first << "," << p.second;
    EXPECT_EQ(rgb[1], p.second % 256);
    EXPECT_EQ(rgb[2], 128);
  }
}

std::unique_ptr<CaptureDevice> openni2()
{
  std::string error;
  auto device = makeCaptureDevice("openni2", &error);
  EXPECT_TRUE(device) << error;
  return device;
}
}  // namespace

TEST(OpenNI2Backend, ListsTheFakeKinect)
{
  auto device = openni2();
  ASSERT_TRUE(device);
  std::string error;
  const auto devices = device->list(&error);
  ASSERT_EQ(devices.size(), 1u) << error;
  EXPECT_EQ(devices[0].uri, "fake://kinect");
  EXPECT_EQ(devices[0].vendor, "Fake");
}

TEST(OpenNI2Backend, StreamsThePatternUnmirroredWithTheDevicesIntrinsics)
{
  auto device = openni2();
  ASSERT_TRUE(device);
  FrameLog log;
  log.attach(*device);
  std::string error;
  ASSERT_TRUE(device->open(CaptureSettings(), &error)) << error;
  EXPECT_NE(device->description().find("fake://kinect"), std::string::npos) << device->description();
  EXPECT_FALSE(log.waitFor(FrameKind::Depth, 1, 0.3)) << "no stream runs before it is asked for";
  ASSERT_TRUE(device->setStreams(true, true, &error)) << error;
  ASSERT_TRUE(log.waitFor(FrameKind::Depth, 3, 5.0));
  ASSERT_TRUE(log.waitFor(FrameKind::Color, 3, 5.0));
  std::vector<uint8_t> depth_bytes, color_bytes;
  const CaptureFrame depth = log.last(FrameKind::Depth, &depth_bytes), color = log.last(FrameKind::Color, &color_bytes);
  EXPECT_EQ(depth.width, 640);
  EXPECT_EQ(depth.height, 480);
  EXPECT_FALSE(depth.registered);
  expectPattern(depth, color, 1000);
  // The fake reports the field of view of f = 525 px; the unregistered default would be 575.8.
  EXPECT_TRUE(depth.intrinsics.from_device);
  EXPECT_NEAR(depth.intrinsics.fx, 525.0, 0.01);
  EXPECT_NEAR(color.intrinsics.fy, 525.0, 0.01);
  EXPECT_DOUBLE_EQ(color.intrinsics.cx, 319.5);

  // Stopping one stream keeps the other.
  ASSERT_TRUE(device->setStreams(true, false, &error)) << error;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const int colors = log.count(FrameKind::Color);
  EXPECT_TRUE(log.waitFor(FrameKind::Depth, 5, 5.0));
  EXPECT_EQ(log.count(FrameKind::Color), colors);
  device->close();
  EXPECT_FALSE(device->isOpen());
}

TEST(OpenNI2Backend, OpensByIndexAndSerialWithQvgaRegisteredModes)
{
  auto device = openni2();
  ASSERT_TRUE(device);
  FrameLog log;
  log.attach(*device);
  CaptureSettings settings;
  settings.device = "FAKE0001";
  settings.depth_mode = settings.color_mode = {320, 240, 60};
  settings.depth_registration = true;
  std::string error;
  ASSERT_TRUE(device->open(settings, &error)) << error;
  EXPECT_NE(device->description().find("320x240@60"), std::string::npos) << device->description();
  ASSERT_TRUE(device->setStreams(true, true, &error)) << error;
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(log.waitFor(FrameKind::Depth, 30, 5.0));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("QVGA: 30 depth frames in %.2f s\n", seconds);
  ASSERT_TRUE(log.waitFor(FrameKind::Color, 1, 5.0));
  std::vector<uint8_t> depth_bytes, color_bytes;
  const CaptureFrame depth = log.last(FrameKind::Depth, &depth_bytes), color = log.last(FrameKind::Color, &color_bytes);
  EXPECT_EQ(depth.width, 320);
  EXPECT_TRUE(depth.registered);
  expectPattern(depth, color, 1500);
  EXPECT_NEAR(depth.intrinsics.fx, 262.5, 0.01) << "registered depth has the color camera's intrinsics";
  device->close();

  settings = CaptureSettings();
  settings.device = "#1";
  EXPECT_TRUE(device->open(settings, &error)) << error;
  device->close();
  for (const char* wanted : {"#2", "#0", "NOSUCHSERIAL", "fake://other"})
  {
    settings.device = wanted;
    EXPECT_FALSE(device->open(settings, &error)) << wanted;
    EXPECT_NE(error.find("fake://kinect"), std::string::npos) << "the error names the devices there are: " << error;
  }
}

TEST(OpenNI2Backend, UnsupportedModeNamesTheModesOffered)
{
  auto device = openni2();
  ASSERT_TRUE(device);
  CaptureSettings settings;
  settings.depth_mode = {800, 600, 30};
  std::string error;
  EXPECT_FALSE(device->open(settings, &error));
  EXPECT_NE(error.find("unsupported depth mode 800x600@30"), std::string::npos) << error;
  EXPECT_NE(error.find("640x480@30, 320x240@60"), std::string::npos) << error;
  EXPECT_FALSE(device->isOpen());
  settings = CaptureSettings();
  settings.color_mode = {640, 480, 60};
  EXPECT_FALSE(device->open(settings, &error));
  EXPECT_NE(error.find("unsupported color mode 640x480@60"), std::string::npos) << error;
}

TEST(OpenNI2Backend, UnpluggedDeviceIsLostAndOpensAgainOnceReplugged)
{
  auto device = openni2();
  ASSERT_TRUE(device);
  FrameLog log;
  log.attach(*device);
  std::string error;
  ASSERT_TRUE(device->open(CaptureSettings(), &error)) << error;
  ASSERT_TRUE(device->setStreams(true, false, &error)) << error;
  ASSERT_TRUE(log.waitFor(FrameKind::Depth, 2, 5.0));
  EXPECT_FALSE(device->lost());

  test::plugFakeKinect(false);
  for (int i = 0; i < 100 && !device->lost(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(device->lost()) << "OpenNI2's disconnect event reached the device";
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(log.waitFor(FrameKind::Depth, 1, 0.3)) << "an unplugged device sends nothing";
  device->close();
  EXPECT_FALSE(device->open(CaptureSettings(), &error));
  EXPECT_NE(error.find("found no device"), std::string::npos) << error;
  EXPECT_NE(error.find("udev"), std::string::npos) << "the message says what to check: " << error;

  test::plugFakeKinect(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(device->open(CaptureSettings(), &error)) << error;
  EXPECT_FALSE(device->lost());
  ASSERT_TRUE(device->setStreams(true, false, &error)) << error;
  EXPECT_TRUE(log.waitFor(FrameKind::Depth, 2, 5.0)) << "streaming resumes after replugging";
}

TEST(OpenNI2Backend, PlaysAnOniRecordedThroughOpenNI2sRecorder)
{
  const test::TemporaryFile recording{"/tmp/test_capture_device_" + std::to_string(getpid()) + ".oni"};
  const std::string& path = recording.path;
  std::string error;
  ASSERT_TRUE(test::recordFakeKinect(path, 1.0, &error)) << error;
  std::ifstream recorded(path, std::ios::binary | std::ios::ate);
  ASSERT_GT(recorded.tellg(), 100000) << "the recording holds frames";

  auto device = openni2();
  ASSERT_TRUE(device);
  FrameLog log;
  log.attach(*device);
  CaptureSettings settings;
  settings.device = path;
  settings.loop = true;
  settings.playback_speed = 1.0;
  ASSERT_TRUE(device->open(settings, &error)) << error;
  EXPECT_NE(device->description().find("depth 640x480@30"), std::string::npos) << device->description();
  ASSERT_TRUE(device->setStreams(true, true, &error)) << error;
  // A 1 s recording looped: more than 30 frames keep coming.
  EXPECT_TRUE(log.waitFor(FrameKind::Depth, 45, 10.0));
  ASSERT_TRUE(log.waitFor(FrameKind::Color, 1, 5.0));
  std::vector<uint8_t> depth_bytes, color_bytes;
  const CaptureFrame depth = log.last(FrameKind::Depth, &depth_bytes), color = log.last(FrameKind::Color, &color_bytes);
  expectPattern(depth, color, 1000);
  EXPECT_FALSE(depth.registered);
  device->close();

  // Bad recordings: a clear error, no crash.
  settings.device = path + ".missing.oni";
  EXPECT_FALSE(device->open(settings, &error));
  EXPECT_NE(error.find("no such file"), std::string::npos) << error;
  const test::TemporaryFile bad_file{"/tmp/test_capture_device_" + std::to_string(getpid()) + "_bad.oni"};
  const std::string& bad = bad_file.path;
  { std::ofstream(bad) << "this is not a recording\n"; }
  settings.device = bad;
  EXPECT_FALSE(device->open(settings, &error));
  EXPECT_NE(error.find("not an OpenNI2 recording"), std::string::npos) << error;
  {
    // A recording cut short after its header.
    std::ifstream in(path, std::ios::binary);
    std::vector<char> head(300);
    in.read(head.data(), head.size());
    std::ofstream(bad, std::ios::binary).write(head.data(), head.size());
  }
  if (device->open(settings, &error))
  {
    device->setStreams(true, true, &error);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    device->close();
  }
  else
    EXPECT_FALSE(error.empty());
}
#endif

int main(int argc, char** argv)
{
#ifdef FAKE_KINECT_OPENNI2_DIR
  const std::string control = "/tmp/test_capture_device_" + std::to_string(getpid()) + ".control";
  if (!std::getenv("FAKE_KINECT_CONTROL")) setenv("FAKE_KINECT_CONTROL", control.c_str(), 1);
  test::useFakeKinectOpenNI2(argv);
  test::plugFakeKinect(true);
#endif
  ::testing::InitGoogleTest(&argc, argv);
  const int result = RUN_ALL_TESTS();
#ifdef FAKE_KINECT_OPENNI2_DIR
  for (const char* suffix : {"", ".streams"}) std::remove((test::fakeKinectControl() + suffix).c_str());
#endif
  return result;
}
