// The package's nodelets in one manager: odometry republishes the very cloud downsample
// published (registered_cloud and keyframe_cloud are no copies), and no nodelet changes a message
// it received, which every other subscriber in the process shares: depth_to_cloud its depth
// image, downsample the cloud, odometry the downsampled cloud.
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nodelet/loader.h>
#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>

#include <kinect_mapping/ros/shared_ptr_bridge.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "sim_messages.h"

using namespace kinect_mapping;

namespace
{
/// The bytes of a cloud's points and header, to tell later whether anyone changed it.
template <typename C>
std::vector<char> snapshot(const C& cloud)
{
  std::vector<char> bytes(reinterpret_cast<const char*>(cloud.points.data()),
                          reinterpret_cast<const char*>(cloud.points.data() + cloud.points.size()));
  const std::string header = std::to_string(cloud.header.stamp) + cloud.header.frame_id + " " +
                             std::to_string(cloud.header.seq) + " " + std::to_string(cloud.width) + "x" +
                             std::to_string(cloud.height) + (cloud.is_dense ? " dense" : "");
  bytes.insert(bytes.end(), header.begin(), header.end());
  return bytes;
}

std::vector<char> snapshot(const sensor_msgs::Image& image)
{
  std::vector<char> bytes(image.data.begin(), image.data.end());
  const std::string header = std::to_string(image.header.stamp.toNSec()) + image.header.frame_id + " " +
                             std::to_string(image.header.seq) + " " + image.encoding + " " +
                             std::to_string(image.width) + "x" + std::to_string(image.height) + " " +
                             std::to_string(image.step) + " " + std::to_string(image.is_bigendian);
  bytes.insert(bytes.end(), header.begin(), header.end());
  return bytes;
}

/// The first message of each topic, held (so that it stays the object the nodelets share) with
/// what it held when it arrived.
class FirstMessages
{
public:
  template <typename M>
  ros::Subscriber listen(ros::NodeHandle& nh, const std::string& topic)
  {
    return nh.subscribe<M>(topic, 5, [this, topic](const RosConstPtr<M>& msg) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (held_.count(topic)) return;
      held_[topic] = msg;
      address_[topic] = msg.get();
      at_arrival_[topic] = snapshot(*msg);
      changed_.notify_all();
    });
  }

  /// Holds `message` as `key`, as published by the test itself.
  template <typename M>
  void hold(const std::string& key, const boost::shared_ptr<M>& message)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    held_[key] = message;
    address_[key] = message.get();
    at_arrival_[key] = snapshot(*message);
  }

  bool waitFor(const std::string& key, double seconds)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return held_.count(key) > 0; });
  }

  const void* address(const std::string& key)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return address_.count(key) ? address_[key] : nullptr;
  }

  /// Whether message `key` still holds what it held when it arrived.
  template <typename M>
  bool unchanged(const std::string& key)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto& message = *boost::static_pointer_cast<const M>(held_.at(key));
    return snapshot(message) == at_arrival_.at(key);
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, boost::shared_ptr<const void>> held_;
  std::map<std::string, const void*> address_;
  std::map<std::string, std::vector<char>> at_arrival_;
};

/// depth_to_cloud, downsample and odometry in this process, which is their manager, and one
/// frame through them: its first frame starts the odometry, tracked and a keyframe.
class ZeroCopy : public testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    log_ = new FirstMessages;
    loader_ = new nodelet::Loader(false);
    failure_ = run();
  }

  static void TearDownTestSuite()
  {
    subs_.clear();
    delete loader_;
    delete log_;
  }

  void SetUp() override { ASSERT_TRUE(failure_.empty()) << failure_; }

  /// Empty when the frame came through, else what went wrong.
  static std::string run()
  {
    ros::NodeHandle nh;
    subs_ = {
        log_->listen<Cloud>(nh, "cloud"),
        log_->listen<CloudNormal>(nh, "cloud_downsampled"),
        log_->listen<CloudNormal>(nh, "registered_cloud"),
        log_->listen<CloudNormal>(nh, "keyframe_cloud"),
    };
    for (const auto& nodelet : std::map<std::string, std::string>{{"depth_to_cloud", "kinect_mapping/DepthToCloud"},
                                                                  {"downsample", "kinect_mapping/Downsample"},
                                                                  {"odometry", "kinect_mapping/Odometry"}})
      if (!loader_->load(nh.resolveName(nodelet.first), nodelet.second, nodelet::M_string(), nodelet::V_string()))
        return "cannot load " + nodelet.second;

    ros::Publisher depth_pub = nh.advertise<sensor_msgs::Image>("depth/image", 2);
    ros::Publisher info_pub = nh.advertise<sensor_msgs::CameraInfo>("depth/camera_info", 2, true);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30);
    while (depth_pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    if (depth_pub.getNumSubscribers() == 0) return "depth_to_cloud does not subscribe to depth/image";

    SimulatedCameraSettings camera;
    const RenderedFrame frame = renderFrame(makeIndoorRoom(1), scriptedCameraPose(0.0), camera, 0);
    const ros::Time stamp(100.0);
    info_pub.publish(test::cameraInfo(camera.intrinsics, stamp, "camera_depth_optical_frame"));
    ros::WallDuration(0.2).sleep();
    const auto depth = test::depthMessage(frame, stamp, "camera_depth_optical_frame");
    log_->hold("depth/image", depth);
    depth_pub.publish(depth);
    for (const char* topic : {"cloud", "cloud_downsampled", "registered_cloud", "keyframe_cloud"})
      if (!log_->waitFor(topic, 20.0)) return std::string("nothing received on ") + topic;
    return "";
  }

  static FirstMessages* log_;
  static nodelet::Loader* loader_;
  static std::vector<ros::Subscriber> subs_;
  static std::string failure_;
};

FirstMessages* ZeroCopy::log_ = nullptr;
nodelet::Loader* ZeroCopy::loader_ = nullptr;
std::vector<ros::Subscriber> ZeroCopy::subs_;
std::string ZeroCopy::failure_;
}  // namespace

TEST_F(ZeroCopy, RegistrationRepublishesTheCloudDownsamplePublished)
{
  ASSERT_NE(log_->address("cloud_downsampled"), nullptr);
  EXPECT_EQ(log_->address("registered_cloud"), log_->address("cloud_downsampled"));
  EXPECT_EQ(log_->address("keyframe_cloud"), log_->address("cloud_downsampled"));
}

TEST_F(ZeroCopy, NoNodeletChangesAMessageItReceived)
{
  // odometry published its outputs, so all three nodelets are done with the frame.
  EXPECT_TRUE(log_->unchanged<sensor_msgs::Image>("depth/image")) << "depth_to_cloud changed its depth image";
  EXPECT_TRUE(log_->unchanged<Cloud>("cloud")) << "downsample changed the cloud it received";
  EXPECT_TRUE(log_->unchanged<CloudNormal>("cloud_downsampled")) << "odometry changed the cloud it received";
  EXPECT_TRUE(log_->unchanged<CloudNormal>("registered_cloud"));
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_zero_copy");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
