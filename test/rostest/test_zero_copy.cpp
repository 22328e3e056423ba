// Clouds pass between nodelets of one manager by pointer: every subscriber in the manager's
// process sees the very object the publishing nodelet allocated, and the registration nodelet
// republishes the cloud it received without a copy. A subscriber in another process (a relay)
// still receives the same cloud serialized.
#include <condition_variable>
#include <map>
#include <mutex>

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
// Records, per topic, the address of every message received.
class AddressLog
{
public:
  template <typename M>
  ros::Subscriber listen(ros::NodeHandle& nh, const std::string& topic, const std::string& key)
  {
    return nh.subscribe<M>(topic, 5, [this, key](const RosConstPtr<M>& msg) {
      std::lock_guard<std::mutex> lock(mutex_);
      addresses_[key].push_back(msg.get());
      sizes_[key] = msg->size();
      changed_.notify_all();
    });
  }

  bool waitFor(const std::string& key, double seconds)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return !addresses_[key].empty(); });
  }

  const void* first(const std::string& key)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return addresses_[key].empty() ? nullptr : addresses_[key].front();
  }

  size_t size(const std::string& key)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return sizes_[key];
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, std::vector<const void*>> addresses_;
  std::map<std::string, size_t> sizes_;
};

void load(nodelet::Loader& loader, const std::string& name, const std::string& type)
{
  const ros::NodeHandle nh;
  ASSERT_TRUE(loader.load(nh.resolveName(name), type, nodelet::M_string(), nodelet::V_string())) << type;
}
}  // namespace

TEST(ZeroCopy, CloudsReachTheNextNodeletAtTheSameAddress)
{
  ros::NodeHandle nh;
  AddressLog log;
  // Two subscribers per topic in this process, standing in for the next nodelet and a second one.
  std::vector<ros::Subscriber> subs = {
      log.listen<Cloud>(nh, "cloud", "cloud/a"),
      log.listen<Cloud>(nh, "cloud", "cloud/b"),
      log.listen<CloudNormal>(nh, "cloud_downsampled", "cloud_downsampled/a"),
      log.listen<CloudNormal>(nh, "cloud_downsampled", "cloud_downsampled/b"),
      log.listen<CloudNormal>(nh, "registered_cloud", "registered_cloud"),
      log.listen<CloudNormal>(nh, "relayed_cloud_downsampled", "relayed"),
  };

  nodelet::Loader loader(false);
  load(loader, "depth_to_cloud", "kinect_mapping/DepthToCloud");
  load(loader, "downsample", "kinect_mapping/Downsample");
  load(loader, "registration", "kinect_mapping/Registration");

  ros::Publisher depth_pub = nh.advertise<sensor_msgs::Image>("depth/image", 2);
  ros::Publisher info_pub = nh.advertise<sensor_msgs::CameraInfo>("depth/camera_info", 2, true);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30);
  while (depth_pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
  ASSERT_GT(depth_pub.getNumSubscribers(), 0u);

  SimulatedCameraSettings camera;
  const RenderedFrame frame = renderFrame(makeIndoorRoom(1), scriptedCameraPose(0.0), camera, 0);
  // The relay advertises its output only after its first input, so keep publishing the same frame
  // (identical clouds, later stamps) until the relayed copy arrives.
  for (int k = 0; k < 20 && !log.waitFor("relayed", 0.0); ++k)
  {
    const ros::Time stamp(100.0 + k);
    info_pub.publish(test::cameraInfo(camera.intrinsics, stamp, "camera_depth_optical_frame"));
    ros::WallDuration(0.1).sleep();
    depth_pub.publish(test::depthMessage(frame, stamp, "camera_depth_optical_frame"));
    log.waitFor("relayed", 1.0);
  }
  for (const char* key : {"cloud/a", "cloud/b", "cloud_downsampled/a", "cloud_downsampled/b", "registered_cloud",
                          "relayed"})
    ASSERT_TRUE(log.waitFor(key, 5.0)) << "nothing received as " << key;

  EXPECT_EQ(log.first("cloud/a"), log.first("cloud/b"));
  EXPECT_EQ(log.first("cloud_downsampled/a"), log.first("cloud_downsampled/b"));
  EXPECT_NE(log.first("cloud/a"), log.first("cloud_downsampled/a"));
  // What downsample published is what registration received and published on.
  EXPECT_EQ(log.first("cloud_downsampled/a"), log.first("registered_cloud"));
  // The relay's copy crossed a socket: a different object with the same points.
  EXPECT_NE(log.first("relayed"), log.first("cloud_downsampled/a"));
  EXPECT_EQ(log.size("relayed"), log.size("cloud_downsampled/a"));
  EXPECT_EQ(log.size("cloud/a"), 640u * 480u);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_zero_copy");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
