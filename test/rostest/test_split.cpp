// The chain split across two managers must compute what the chain in one manager computes: the
// same rendered frames of a known motion go to both (test_split.test); every frame's odometry must
// agree between the two within a tight bound (the nodelets are deterministic, only the transport
// differs: pointers in one manager, serialized clouds between two), follow the known motion as
// in test_chain, and both maps must end up the same size.
#include <algorithm>
#include <condition_variable>
#include <map>
#include <mutex>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/master.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <kinect_mapping/sim/simulated_scene.h>

#include "sim_messages.h"

using namespace kinect_mapping;

namespace
{
const std::string kCameraFrame = "camera_depth_optical_frame";
const char* const kChains[] = {"single", "split"};

// What one chain publishes.
struct ChainOutput
{
  std::map<ros::Time, nav_msgs::OdometryConstPtr> odoms;
  size_t map_points = 0;
  size_t keyframes = 0;
  ros::Subscriber odom_sub, map_sub, path_sub;
};

class SplitTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    depth_pub_ = nh_.advertise<sensor_msgs::Image>("/camera/depth/image_raw", 5);
    info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("/camera/depth/camera_info", 5);
    for (const std::string chain : kChains)
    {
      ChainOutput& out = outputs_[chain];
      out.odom_sub = nh_.subscribe<nav_msgs::Odometry>("/" + chain + "/odom", 50, [this, &out](const nav_msgs::OdometryConstPtr& odom) {
        std::lock_guard<std::mutex> lock(mutex_);
        out.odoms[odom->header.stamp] = odom;
        changed_.notify_all();
      });
      out.map_sub = nh_.subscribe<sensor_msgs::PointCloud2>(
          "/" + chain + "/map_cloud", 2, [this, &out](const sensor_msgs::PointCloud2ConstPtr& map) {
            std::lock_guard<std::mutex> lock(mutex_);
            out.map_points = map->width * map->height;
            changed_.notify_all();
          });
      out.path_sub = nh_.subscribe<nav_msgs::Path>("/" + chain + "/path", 2, [this, &out](const nav_msgs::PathConstPtr& path) {
        std::lock_guard<std::mutex> lock(mutex_);
        out.keyframes = path->poses.size();
        changed_.notify_all();
      });
    }
    // Both chains subscribe lazily, from their odometry nodelet back to depth_to_cloud; the
    // split one through the other manager.
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(40);
    while (depth_pub_.getNumSubscribers() < 2 && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    ASSERT_EQ(depth_pub_.getNumSubscribers(), 2u) << "not both chains' depth_to_cloud subscribed";
    std::string error;
    ASSERT_TRUE(tf_buffer_.canTransform("base_link", kCameraFrame, ros::Time(0), ros::Duration(10.0), &error)) << error;
    T_base_camera_ = tf2::transformToEigen(tf_buffer_.lookupTransform("base_link", kCameraFrame, ros::Time(0)));
    // The odometry nodelets find the mount on /tf_static too: give them a moment to have it
    // before the first frame, whose pose fixes the odom frame.
    ros::WallDuration(1.0).sleep();
  }

  nav_msgs::OdometryConstPtr find(const std::string& chain, const ros::Time& stamp)
  {
    // PCL headers keep microseconds: a frame's odometry is stamped within one of the image.
    const auto& odoms = outputs_[chain].odoms;
    auto it = odoms.lower_bound(stamp - ros::Duration(1e-6));
    return it != odoms.end() && it->first <= stamp + ros::Duration(1e-6) ? it->second : nullptr;
  }

  // Publishes a rendered frame and waits for both chains' odometry of it.
  std::pair<nav_msgs::OdometryConstPtr, nav_msgs::OdometryConstPtr> track(const Isometry& T_world_camera,
                                                                          const ros::Time& stamp, unsigned index)
  {
    const RenderedFrame frame = renderFrame(scene_, T_world_camera, camera_, index);
    info_pub_.publish(test::cameraInfo(camera_.intrinsics, stamp, kCameraFrame));
    ros::WallDuration(0.01).sleep();
    depth_pub_.publish(test::depthMessage(frame, stamp, kCameraFrame));
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::seconds(15), [&] { return find("single", stamp) && find("split", stamp); });
    return {find("single", stamp), find("split", stamp)};
  }

  Isometry cameraPose(const nav_msgs::Odometry& odom) const
  {
    EXPECT_EQ(odom.child_frame_id, "base_link");
    Isometry T_odom_base;
    tf2::fromMsg(odom.pose.pose, T_odom_base);
    return T_odom_base * T_base_camera_;
  }

  ros::NodeHandle nh_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_{tf_buffer_};
  Isometry T_base_camera_ = Isometry::Identity();
  ros::Publisher depth_pub_, info_pub_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, ChainOutput> outputs_;

  SimulatedScene scene_ = makeIndoorRoom(1);
  // The basic sensor model: these tests exercise the chain's handling of its input, not the sensor.
  SimulatedCameraSettings camera_ = [] {
    SimulatedCameraSettings camera;
    camera.noise_model = NoiseModel::basic;
    return camera;
  }();
};

double angleDeg(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }

// The nodes that publish (`kind` 0) or subscribe to (1) `topic`, from the master.
std::vector<std::string> nodesOf(const std::string& topic, int kind)
{
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  std::vector<std::string> nodes;
  if (!ros::master::execute("getSystemState", args, result, payload, true)) return nodes;
  for (int i = 0; i < payload[kind].size(); ++i)
    if (static_cast<std::string>(payload[kind][i][0]) == topic)
      for (int j = 0; j < payload[kind][i][1].size(); ++j) nodes.push_back(payload[kind][i][1][j]);
  return nodes;
}

bool contains(const std::vector<std::string>& nodes, const std::string& node)
{
  return std::find(nodes.begin(), nodes.end(), node) != nodes.end();
}
}  // namespace

TEST_F(SplitTest, TheSplitChainsCloudsGoFromOneManagerToTheOther)
{
  // Nodelets talk through their manager's node: the organized clouds cross processes.
  EXPECT_TRUE(contains(nodesOf("/split/cloud", 0), "/split/camera_manager"));
  EXPECT_TRUE(contains(nodesOf("/split/cloud", 1), "/split/manager"));
  EXPECT_FALSE(contains(nodesOf("/split/cloud", 1), "/split/camera_manager"));
  EXPECT_TRUE(contains(nodesOf("/single/cloud", 1), "/single/manager"));
}

TEST_F(SplitTest, TheSplitChainComputesTheSameOdometryAndMapAsOneManager)
{
  const int frames = 45;
  const double frame_period = 1.0 / 15.0;  // every second frame of the 30 Hz path, as test_chain
  double max_translation_difference = 0.0, max_rotation_difference = 0.0;
  Isometry previous_truth, previous_estimate;
  for (int k = 0; k < frames; ++k)
  {
    const Isometry truth = scriptedCameraPose(k * frame_period);
    const ros::Time stamp = microsecondStamp(1000.0 + k * frame_period);
    const auto odoms = track(truth, stamp, k);
    ASSERT_TRUE(odoms.first) << "no odometry from the single-manager chain for frame " << k;
    ASSERT_TRUE(odoms.second) << "no odometry from the split chain for frame " << k;
    EXPECT_LT(odoms.first->pose.covariance[0], 1.0) << "frame " << k << " not tracked by the single-manager chain";
    EXPECT_LT(odoms.second->pose.covariance[0], 1.0) << "frame " << k << " not tracked by the split chain";

    const Isometry single = cameraPose(*odoms.first), split = cameraPose(*odoms.second);
    const Isometry difference = single.inverse() * split;
    max_translation_difference = std::max(max_translation_difference, difference.translation().norm());
    max_rotation_difference = std::max(max_rotation_difference, angleDeg(difference));
    EXPECT_LT(difference.translation().norm(), 1e-4) << "frame " << k;
    EXPECT_LT(angleDeg(difference), 0.01) << "frame " << k;

    if (k > 0)
    {
      const Isometry error = (previous_truth.inverse() * truth).inverse() * (previous_estimate.inverse() * split);
      EXPECT_LT(error.translation().norm(), 0.01) << "frame " << k;
      EXPECT_LT(angleDeg(error), 1.0) << "frame " << k;
    }
    previous_truth = truth;
    previous_estimate = split;
  }
  ROS_INFO("split vs single manager over %d frames: at most %.3g m and %.3g deg apart", frames,
           max_translation_difference, max_rotation_difference);

  // The same keyframes make the same map; each map is republished within a second of a change.
  std::unique_lock<std::mutex> lock(mutex_);
  const ChainOutput &single = outputs_["single"], &split = outputs_["split"];
  changed_.wait_for(lock, std::chrono::seconds(15), [&] {
    return single.map_points > 10000 && single.map_points == split.map_points && single.keyframes > 0 &&
           single.keyframes == split.keyframes;
  });
  ROS_INFO("maps: %zu points from %zu keyframes (single), %zu points from %zu keyframes (split)", single.map_points,
           single.keyframes, split.map_points, split.keyframes);
  EXPECT_GT(single.map_points, 10000u);
  EXPECT_EQ(single.map_points, split.map_points);
  EXPECT_GT(single.keyframes, 1u);
  EXPECT_EQ(single.keyframes, split.keyframes);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_split");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
