// kinect_mapping/Capture through the real OpenNI2 library on a machine without a camera: the
// manager's OpenNI2 sees only the fake Kinect driver (test/fixtures/fake_oni_driver). The nodelet
// lists and opens the device, streams only while subscribed, publishes the driver's pattern on
// openni2_launch's topics, survives unplugging and replugging, plays an .oni that OpenNI2's
// recorder wrote from the fake device, and reports bad input without taking the manager down.
//
// `test_capture manager ARGS` is the test's nodelet manager: the nodelet executable, started
// with the fixture's OpenNI2 first on the library path.
#include <unistd.h>

#include <condition_variable>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>

#include <gtest/gtest.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/capture_device.h>

#ifndef FAKE_KINECT_OPENNI2_DIR
#error "test_capture needs OpenNI2 (libopenni2-dev), which builds the fake Kinect driver"
#endif
#include "../fixtures/fake_oni_driver/fake_kinect.h"

using namespace kinect_mapping;

namespace
{
constexpr double kTimeout = 10.0;

// The newest message of a topic and how many arrived.
template <typename M>
class Latest
{
public:
  void subscribe(const std::string& topic)
  {
    subscriber_ = ros::NodeHandle().subscribe<M>(topic, 5, [this](const boost::shared_ptr<const M>& msg) {
      std::lock_guard<std::mutex> lock(mutex_);
      last_ = msg;
      ++count_;
      changed_.notify_all();
    });
  }
  void unsubscribe() { subscriber_.shutdown(); }

  /// Waits for `n` more messages; the newest one, or null on timeout.
  boost::shared_ptr<const M> waitFor(int n = 1, double seconds = kTimeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const int target = count_ + n;
    if (!changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return count_ >= target; })) return nullptr;
    return last_;
  }

  int count()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  boost::shared_ptr<const M> last_;
  int count_ = 0;
  // After what their callbacks use, so destroyed before it: no callback runs on members already gone.
  ros::Subscriber subscriber_;
};

// What the nodes said on /rosout.
class RosoutLog
{
public:
  void subscribe()
  {
    subscriber_ = ros::NodeHandle().subscribe<rosgraph_msgs::Log>("/rosout", 100, [this](const rosgraph_msgs::LogConstPtr& log) {
      std::lock_guard<std::mutex> lock(mutex_);
      logs_.push_back(log);
      changed_.notify_all();
    });
  }

  /// Waits for a message at `level` or above containing every one of `parts`; its text or "".
  std::string waitFor(uint8_t level, std::vector<std::string> parts, double seconds = kTimeout)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    std::string found;
    changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] {
      for (const auto& log : logs_)
      {
        bool all = log->level >= level;
        for (const auto& part : parts) all = all && log->msg.find(part) != std::string::npos;
        if (all) found = log->msg;
        if (all) return true;
      }
      return false;
    });
    return found;
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<rosgraph_msgs::LogConstPtr> logs_;
  // After what their callbacks use, so destroyed before it: no callback runs on members already gone.
  ros::Subscriber subscriber_;
};

RosoutLog& rosout()
{
  static RosoutLog log;
  return log;
}

// Waits until the fake driver reports this many running streams.
bool waitForStreams(int depth, int color, double seconds = kTimeout)
{
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < end)
  {
    const test::FakeStreams s = test::fakeKinectStreams();
    if (s.depth == depth && s.color == color) return true;
    ros::WallDuration(0.02).sleep();
  }
  return false;
}

// Loads a Capture nodelet into the manager with these private parameters.
bool loadCapture(const std::string& name, const std::map<std::string, std::string>& params)
{
  for (const auto& p : params)
  {
    // Numbers and booleans as such, the rest as strings.
    if (p.second == "true" || p.second == "false")
      ros::param::set(name + "/" + p.first, p.second == "true");
    else if (!p.second.empty() && p.second.find_first_not_of("0123456789.") == std::string::npos)
      ros::param::set(name + "/" + p.first, std::stod(p.second));
    else
      ros::param::set(name + "/" + p.first, p.second);
  }
  nodelet::NodeletLoad load;
  load.request.name = name;
  load.request.type = "kinect_mapping/Capture";
  return ros::service::waitForService("/manager/load_nodelet", 10000) &&
         ros::service::call("/manager/load_nodelet", load) && load.response.success;
}

bool unload(const std::string& name)
{
  nodelet::NodeletUnload unload;
  unload.request.name = name;
  return ros::service::call("/manager/unload_nodelet", unload) && unload.response.success;
}

uint16_t depthAt(const sensor_msgs::Image& image, int u, int v)
{
  uint16_t value;
  std::memcpy(&value, &image.data[static_cast<size_t>(v) * image.step + 2 * u], 2);
  return value;
}

// The fake's pattern: depth = offset + u + v mm, color = (u % 256, v % 256, 128), unmirrored.
void expectDepthPattern(const sensor_msgs::Image& depth, int offset)
{
  EXPECT_EQ(depth.encoding, sensor_msgs::image_encodings::TYPE_16UC1);
  EXPECT_EQ(depth.step, 2 * depth.width);
  for (const auto& p : {std::make_pair(0, 0), std::make_pair(int(depth.width) - 1, 0), std::make_pair(33, int(depth.height) - 1)})
    EXPECT_EQ(depthAt(depth, p.first, p.second), offset + p.first + p.second) << "depth at " << p.first << "," << p.second;
}

void expectColorPattern(const sensor_msgs::Image& color)
{
  EXPECT_EQ(color.encoding, sensor_msgs::image_encodings::RGB8);
  for (const auto& p : {std::make_pair(0, 0), std::make_pair(300, 7), std::make_pair(int(color.width) - 1, int(color.height) - 1)})
  {
    const uint8_t* rgb = &color.data[static_cast<size_t>(p.second) * color.step + 3 * p.first];
    EXPECT_EQ(rgb[0], p.first % 256) << "red at " << p.first << "," << p.second;
    EXPECT_EQ(rgb[1], p.second % 256);
    EXPECT_EQ(rgb[2], 128);
  }
}

std::string temporaryPath(const std::string& suffix)
{
  return "/tmp/test_capture_" + std::to_string(getpid()) + suffix;
}
}  // namespace

TEST(Capture, OpenNI2ListsTheFakeKinectAndTheNodeletOpensIt)
{
  ASSERT_TRUE(loadCapture("/camera/capture", {{"retry_interval", "0.2"}, {"max_retry_interval", "0.5"}, {"frame_timeout", "2.0"}}));
  std::string error;
  auto device = makeCaptureDevice("openni2", &error);
  ASSERT_TRUE(device) << error;
  const auto devices = device->list(&error);
  ASSERT_EQ(devices.size(), 1u) << error;
  EXPECT_EQ(devices[0].uri, "fake://kinect");
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::INFO, {"Opened Fake Kinect (fake://kinect)"}).empty())
      << "the nodelet opened the first device it found";
}

TEST(Capture, StreamsOnlyWhileSubscribedOnOpenni2LaunchTopics)
{
  // Opened, and nothing streams without subscribers.
  ros::WallDuration(0.5).sleep();
  EXPECT_TRUE(waitForStreams(0, 0, 0.1));

  Latest<sensor_msgs::Image> depth;
  Latest<sensor_msgs::CameraInfo> depth_info;
  depth.subscribe("/camera/depth/image_raw");
  depth_info.subscribe("/camera/depth/camera_info");
  auto image = depth.waitFor(2);
  auto info = depth_info.waitFor();
  ASSERT_TRUE(image && info) << "depth streams once subscribed";
  EXPECT_TRUE(waitForStreams(1, 0)) << "only the stream that has subscribers runs";
  EXPECT_EQ(image->width, 640u);
  EXPECT_EQ(image->height, 480u);
  EXPECT_EQ(image->header.frame_id, "camera_depth_optical_frame");
  EXPECT_LT(std::abs((ros::Time::now() - image->header.stamp).toSec()), 1.0);
  expectDepthPattern(*image, 1000);
  EXPECT_EQ(info->header.frame_id, "camera_depth_optical_frame");
  EXPECT_EQ(info->width, 640u);
  EXPECT_NEAR(info->K[0], 525.0, 0.01) << "from the device's field of view, not the 575.8 default";
  EXPECT_DOUBLE_EQ(info->K[2], 319.5);

  Latest<sensor_msgs::Image> color;
  color.subscribe("/camera/rgb/image_raw");
  auto rgb = color.waitFor(2);
  ASSERT_TRUE(rgb);
  EXPECT_TRUE(waitForStreams(1, 1));
  EXPECT_EQ(rgb->header.frame_id, "camera_rgb_optical_frame");
  expectColorPattern(*rgb);

  depth.unsubscribe();
  depth_info.unsubscribe();
  color.unsubscribe();
  EXPECT_TRUE(waitForStreams(0, 0)) << "streams stop when the last subscriber leaves";
}

TEST(Capture, ResumesAfterTheDeviceIsUnpluggedAndReplugged)
{
  Latest<sensor_msgs::Image> depth;
  depth.subscribe("/camera/depth/image_raw");
  ASSERT_TRUE(depth.waitFor(2));

  test::plugFakeKinect(false);
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::WARN, {"fake://kinect", "disconnected"}).empty());
  ros::WallDuration(0.2).sleep();
  EXPECT_FALSE(depth.waitFor(1, 0.5)) << "nothing is published while the device is away";
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::ERROR, {"found no device", "udev"}).empty())
      << "while it is away, the nodelet says what to check";

  test::plugFakeKinect(true);
  const ros::WallTime replugged = ros::WallTime::now();
  auto image = depth.waitFor(2, 15.0);
  ASSERT_TRUE(image) << "streaming resumes after replugging";
  ROS_INFO("streaming again %.2f s after replugging", (ros::WallTime::now() - replugged).toSec());
  expectDepthPattern(*image, 1000);
}

TEST(Capture, BadInputGivesClearErrorsAndTheOtherNodeletsKeepRunning)
{
  const test::TemporaryFile corrupt{temporaryPath("_corrupt.oni")};
  { std::ofstream(corrupt.path) << "not a recording\n"; }
  ASSERT_TRUE(loadCapture("/bad_mode/capture", {{"depth_mode", "800x600@30"}, {"retry_interval", "0.2"}}));
  ASSERT_TRUE(loadCapture("/missing/capture", {{"device", temporaryPath("_missing.oni")}}));
  ASSERT_TRUE(loadCapture("/corrupt/capture", {{"device", corrupt.path}}));
  ASSERT_TRUE(loadCapture("/bad_backend/capture", {{"backend", "kinect2"}}));
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::ERROR, {"unsupported depth mode 800x600@30", "640x480@30, 320x240@60"}).empty());
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::ERROR, {"cannot open the recording", "_missing.oni"}).empty());
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::ERROR, {"not an OpenNI2 recording"}).empty());
  EXPECT_FALSE(rosout().waitFor(rosgraph_msgs::Log::ERROR, {"unknown backend 'kinect2'"}).empty());

  // The manager and its other nodelets live on: the camera still feeds DepthToCloud.
  Latest<sensor_msgs::PointCloud2> cloud;
  cloud.subscribe("/cloud");
  auto points = cloud.waitFor(2);
  ASSERT_TRUE(points) << "DepthToCloud, in the same manager, still turns the camera's depth into clouds";
  EXPECT_EQ(points->width, 640u);
  cloud.unsubscribe();
  for (const char* name : {"/bad_mode/capture", "/missing/capture", "/corrupt/capture", "/bad_backend/capture"})
    EXPECT_TRUE(unload(name)) << name;
}

TEST(Capture, PlaysAnOniRecordedByOpenNI2FromTheFakeKinect)
{
  const test::TemporaryFile recording{temporaryPath(".oni")};
  std::string error;
  ASSERT_TRUE(test::recordFakeKinect(recording.path, 1.0, &error)) << error;
  ASSERT_TRUE(loadCapture("/playback/capture", {{"device", recording.path}, {"loop", "true"}, {"skip_frames", "1"}}));
  Latest<sensor_msgs::Image> depth, color;
  depth.subscribe("/playback/depth/image_raw");
  color.subscribe("/playback/rgb/image_raw");
  auto image = depth.waitFor(1);
  auto rgb = color.waitFor(1);
  ASSERT_TRUE(image && rgb) << "the recording plays";
  expectDepthPattern(*image, 1000);
  expectColorPattern(*rgb);
  // 30 frames per second, every second one published, looping past the 1 s recording.
  const int before = depth.count();
  ros::WallDuration(2.0).sleep();
  const int published = depth.count() - before;
  ROS_INFO("playback with skip_frames 1: %d depth images in 2 s", published);
  EXPECT_GE(published, 10);
  EXPECT_LE(published, 40);
  depth.unsubscribe();
  color.unsubscribe();
  EXPECT_TRUE(unload("/playback/capture"));
}

TEST(Capture, QvgaAt60HzRegisteredToColorOpenedBySerial)
{
  ASSERT_TRUE(loadCapture("/qvga/capture", {{"device", "FAKE0001"},
                                             {"depth_mode", "320x240@60"},
                                             {"color_mode", "320x240@60"},
                                             {"depth_registration", "true"}}));
  Latest<sensor_msgs::Image> depth;
  Latest<sensor_msgs::CameraInfo> info;
  depth.subscribe("/qvga/depth/image_raw");
  info.subscribe("/qvga/depth/camera_info");
  auto image = depth.waitFor(2);
  auto camera = info.waitFor();
  ASSERT_TRUE(image && camera);
  EXPECT_EQ(image->width, 320u);
  EXPECT_EQ(image->header.frame_id, "camera_rgb_optical_frame") << "registered depth is in the color camera's frame";
  expectDepthPattern(*image, 1500);
  EXPECT_NEAR(camera->K[0], 262.5, 0.01);
  const int before = depth.count();
  ros::WallDuration(2.0).sleep();
  const int published = depth.count() - before;
  ROS_INFO("QVGA: %d depth images in 2 s", published);
  EXPECT_GT(published, 70) << "more than VGA's 30 Hz";
  depth.unsubscribe();
  info.unsubscribe();
  EXPECT_TRUE(unload("/qvga/capture"));
}

int main(int argc, char** argv)
{
  if (argc > 1 && std::string(argv[1]) == "manager")
  {
    // The test's nodelet manager, its OpenNI2 pointed at the fake Kinect.
    const std::string dir = FAKE_KINECT_OPENNI2_DIR;
    const char* current = std::getenv("LD_LIBRARY_PATH");
    setenv("LD_LIBRARY_PATH", (current && *current ? dir + ":" + current : dir).c_str(), 1);
    argv[0] = const_cast<char*>(NODELET_EXECUTABLE);
    execv(NODELET_EXECUTABLE, argv);
    std::perror("test_capture manager: execv " NODELET_EXECUTABLE);
    return 1;
  }
  test::useFakeKinectOpenNI2(argv);
  test::plugFakeKinect(true);
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_capture");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  rosout().subscribe();
  const int result = RUN_ALL_TESTS();
  for (const char* suffix : {"", ".streams"}) std::remove((test::fakeKinectControl() + suffix).c_str());
  return result;
}
