// The map accumulator on odometry and keyframes whose stamps a recorder or a second odometry
// spoiled (test_map_stamps.test): a keyframe 0.1 s late is dropped and the trajectory goes on as
// one sequence; time going back 6 s restarts the map and its trajectory, as a looping bag must.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>

#include <kinect_mapping/SaveTrajectory.h>
#include <kinect_mapping/types.h>

#include "ros_test_support.h"

using kinect_mapping::test::RemoveOnExit;
using kinect_mapping::test::waitFor;

namespace
{
// Three faces of a box's corner 1.5 m ahead of the camera.
boost::shared_ptr<kinect_mapping::CloudNormal> corner(const ros::Time& stamp)
{
  auto cloud = boost::make_shared<kinect_mapping::CloudNormal>();
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      for (int face = 0; face < 3; ++face)
      {
        const float u = 0.02f * i, v = 0.02f * j;
        const float xyz[3][3] = {{u, v, 0.0f}, {u, 0.0f, v}, {0.0f, u, v}};
        kinect_mapping::PointNormal p;
        p.x = xyz[face][0];
        p.y = xyz[face][1];
        p.z = xyz[face][2] + 1.5f;
        p.normal_x = face == 2;
        p.normal_y = face == 1;
        p.normal_z = face == 0;
        cloud->push_back(p);
      }
  cloud->header.frame_id = "camera";
  pcl_conversions::toPCL(stamp, cloud->header.stamp);
  return cloud;
}

class MapStampsTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 50);
    cloud_pub_ = nh_.advertise<kinect_mapping::CloudNormal>("keyframe_cloud", 50);
    ASSERT_TRUE(waitFor([&] { return odom_pub_.getNumSubscribers() > 0 && cloud_pub_.getNumSubscribers() > 0; }, 20))
        << "the map accumulator does not subscribe";
    ASSERT_TRUE(ros::service::waitForService("map_accumulator/save_trajectory", ros::Duration(20)));
  }

  /// A tracked keyframe at `stamp`, the base `x` m along its x axis: the odometry first, then the
  /// cloud, as the Odometry nodelet publishes them.
  void keyframe(double stamp, double x)
  {
    auto odom = boost::make_shared<nav_msgs::Odometry>();
    odom->header.stamp = ros::Time(stamp);
    odom->header.frame_id = "odom";
    odom->child_frame_id = "base_link";
    odom->pose.pose.position.x = x;
    odom->pose.pose.orientation.w = 1.0;
    odom->pose.covariance[0] = 1e-4;
    odom_pub_.publish(odom);
    cloud_pub_.publish(corner(ros::Time(stamp)));
    ros::WallDuration(0.3).sleep();
  }

  /// The stamps of the trajectory that ~save_trajectory writes.
  std::vector<double> trajectoryStamps()
  {
    const std::string path = (std::filesystem::temp_directory_path() / "test_map_stamps_trajectory.txt").string();
    RemoveOnExit remove{path};
    kinect_mapping::SaveTrajectory save;
    save.request.path = path;
    EXPECT_TRUE(ros::service::call("map_accumulator/save_trajectory", save));
    std::vector<double> stamps;
    std::ifstream file(path);
    std::string line;
    while (std::getline(file, line))
      if (!line.empty() && line[0] != '#') stamps.push_back(std::stod(line));
    return stamps;
  }

  ros::NodeHandle nh_;
  ros::Publisher odom_pub_, cloud_pub_;
};

TEST_F(MapStampsTest, ALateKeyframeIsDroppedAndOnlyAJumpBackRestarts)
{
  keyframe(10.0, 0.00);
  keyframe(10.2, 0.05);
  keyframe(10.4, 0.10);
  keyframe(10.3, 0.075);  // 0.1 s late: out of order
  keyframe(10.6, 0.15);
  std::vector<double> stamps;
  EXPECT_TRUE(waitFor([&] { return (stamps = trajectoryStamps()).size() >= 4; }, 5));
  EXPECT_EQ(stamps, (std::vector<double>{10.0, 10.2, 10.4, 10.6})) << "the late keyframe restarted the map";

  keyframe(4.6, 0.00);  // 6 s back: a bag that looped
  keyframe(4.8, 0.05);
  EXPECT_TRUE(waitFor([&] { return (stamps = trajectoryStamps()) == std::vector<double>{4.6, 4.8}; }, 5))
      << stamps.size() << " poses: the jump back did not restart the trajectory";
}
}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_map_stamps");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
