// simulation.launch end to end: the estimate must follow the simulated camera's ground truth
// (world -> camera_groundtruth, which the simulated camera sends at each image's stamp) while the
// map grows.
#include <map>
#include <mutex>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "ros_test_support.h"

namespace
{
double angleDeg(const Eigen::Isometry3d& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }
}  // namespace

TEST(Simulation, EstimateFollowsGroundTruthAndTheMapGrows)
{
  ros::NodeHandle nh;
  tf2_ros::Buffer buffer(ros::Duration(60));
  tf2_ros::TransformListener listener(buffer);
  std::mutex mutex;
  size_t map_points = 0;
  ros::Subscriber map_sub = nh.subscribe<sensor_msgs::PointCloud2>(
      "/mapping/map_cloud", 1, [&](const sensor_msgs::PointCloud2ConstPtr& map) {
        std::lock_guard<std::mutex> lock(mutex);
        map_points = map->width * map->height;
      });
  std::map<ros::Time, nav_msgs::OdometryConstPtr> odoms;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>(
      "/mapping/odom", 100, [&](const nav_msgs::OdometryConstPtr& odom) {
        std::lock_guard<std::mutex> lock(mutex);
        odoms[odom->header.stamp] = odom;
      });
  const auto odomCount = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return odoms.size();
  };

  // A few seconds of the live chain, however many frames the machine processes in them.
  kinect_mapping::test::waitFor([&] { return odomCount() >= 60; }, 20);
  odom_sub.shutdown();
  std::map<ros::Time, nav_msgs::OdometryConstPtr> received;
  {
    std::lock_guard<std::mutex> lock(mutex);
    received = odoms;
  }
  ASSERT_GE(received.size(), 20u) << "too few odometry messages came out of simulation.launch";

  // The odometry is of the base; the camera sits on it at the launch file's static mount.
  const std::string base = received.begin()->second->child_frame_id;
  const std::string camera = "camera_rgb_optical_frame";
  std::string error;
  ASSERT_TRUE(buffer.canTransform(base, camera, ros::Time(0), ros::Duration(5), &error)) << error;
  const Eigen::Isometry3d T_base_camera = tf2::transformToEigen(buffer.lookupTransform(base, camera, ros::Time(0)));

  // Every tracked frame's motion since the first tracked frame, against the ground truth's over
  // the same stamps: the frames are the simulator's, so its transform has each odometry's stamp.
  int tracked = 0, compared = 0;
  bool have_first = false;
  Eigen::Isometry3d first_estimate, first_truth;
  double worst_translation = 0.0, worst_rotation = 0.0;
  for (const auto& stamped : received)
  {
    const nav_msgs::Odometry& odom = *stamped.second;
    if (!(odom.pose.covariance[0] < 1.0)) continue;
    ++tracked;
    if (!buffer.canTransform("world", "camera_groundtruth", stamped.first, ros::Duration(1), &error)) continue;
    Eigen::Isometry3d T_odom_base;
    tf2::fromMsg(odom.pose.pose, T_odom_base);
    const Eigen::Isometry3d estimate = T_odom_base * T_base_camera;
    const Eigen::Isometry3d truth =
        tf2::transformToEigen(buffer.lookupTransform("world", "camera_groundtruth", stamped.first));
    if (!have_first)
    {
      first_estimate = estimate;
      first_truth = truth;
      have_first = true;
      continue;
    }
    ++compared;
    const Eigen::Isometry3d error_pose = (first_truth.inverse() * truth).inverse() * (first_estimate.inverse() * estimate);
    const double translation = error_pose.translation().norm();
    const double rotation = angleDeg(error_pose);
    worst_translation = std::max(worst_translation, translation);
    worst_rotation = std::max(worst_rotation, rotation);
    EXPECT_LT(translation, 0.05) << "frame at " << stamped.first;
    EXPECT_LT(rotation, 2.0) << "frame at " << stamped.first;
  }
  ROS_INFO("%zu odometry messages, %d tracked, %d compared with the ground truth: worst %.3f m, %.2f deg",
           received.size(), tracked, compared, worst_translation, worst_rotation);
  // A frame is lost now and then under load; most are tracked, and nearly all have ground truth.
  EXPECT_GE(tracked, 0.9 * received.size());
  EXPECT_GE(compared + 1, 0.9 * tracked);

  // The estimate and the ground truth both hang off the map frame, as rviz shows them side by side.
  EXPECT_TRUE(buffer.canTransform("map", camera, ros::Time(0), ros::Duration(5), &error)) << error;
  EXPECT_TRUE(buffer.canTransform("map", "camera_groundtruth", ros::Time(0), ros::Duration(5), &error)) << error;

  EXPECT_TRUE(kinect_mapping::test::waitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return map_points > 10000;
      },
      5))
      << "map_cloud holds " << map_points << " points";
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_simulation");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
