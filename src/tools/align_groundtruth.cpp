// Puts a bag's ground truth beside the estimate, for rviz: TUM bags and the output of tum_to_bag
// and simulate_bag carry it as world -> camera_groundtruth on /tf, in a world frame that the
// mapping chain's map frame knows nothing of. Once both the estimate (map -> camera_frame) and the
// ground truth are in tf, this publishes map -> world on /tf_static so that the ground truth
// coincides with the estimate at that moment; from then on the two part by the odometry's drift.
// When the clock jumps back (a looping bag) it aligns again.
#include <cstdio>
#include <memory>
#include <string>

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <kinect_mapping/types.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: rosrun kinect_mapping align_groundtruth [ROS remappings and _param:=value]\n"
    "Publishes map_frame -> world_frame on /tf_static (latched) so that groundtruth_frame meets\n"
    "camera_frame at the first moment both are in tf; aligns again after the clock jumps back.\n"
    "Private parameters:\n"
    "  ~map_frame          map\n"
    "  ~camera_frame       camera_rgb_optical_frame (the frame the ground truth is of)\n"
    "  ~world_frame        world\n"
    "  ~groundtruth_frame  camera_groundtruth\n";
}  // namespace

int main(int argc, char** argv)
{
  if (printHelpIfAsked(argc, argv, kUsage)) return 0;
  ros::init(argc, argv, "align_groundtruth");
  ros::NodeHandle nh, pnh("~");
  const std::string map_frame = pnh.param<std::string>("map_frame", "map");
  const std::string camera_frame = pnh.param<std::string>("camera_frame", "camera_rgb_optical_frame");
  const std::string world_frame = pnh.param<std::string>("world_frame", "world");
  const std::string groundtruth_frame = pnh.param<std::string>("groundtruth_frame", "camera_groundtruth");

  auto buffer = std::make_unique<tf2_ros::Buffer>(ros::Duration(30));
  auto listener = std::make_unique<tf2_ros::TransformListener>(*buffer);
  tf2_ros::StaticTransformBroadcaster broadcaster;
  bool aligned = false;
  ros::Time last_now;
  ros::Timer timer = nh.createTimer(ros::Duration(0.2), [&](const ros::TimerEvent&) {
    const ros::Time now = ros::Time::now();
    if (now < last_now)
    {
      // The bag started again: its first frames meet a new odometry.
      listener.reset();
      buffer = std::make_unique<tf2_ros::Buffer>(ros::Duration(30));
      listener = std::make_unique<tf2_ros::TransformListener>(*buffer);
      aligned = false;
    }
    last_now = now;
    if (aligned) return;
    try
    {
      // The newest estimate, and the ground truth at its stamp (interpolated in the ground truth).
      const geometry_msgs::TransformStamped estimate = buffer->lookupTransform(map_frame, camera_frame, ros::Time(0));
      if (!buffer->canTransform(world_frame, groundtruth_frame, estimate.header.stamp)) return;
      const geometry_msgs::TransformStamped truth =
          buffer->lookupTransform(world_frame, groundtruth_frame, estimate.header.stamp);
      const Isometry T_map_world =
          orthonormalized(tf2::transformToEigen(estimate) * tf2::transformToEigen(truth).inverse());
      geometry_msgs::TransformStamped transform = tf2::eigenToTransform(T_map_world);
      transform.header.stamp = estimate.header.stamp;
      transform.header.frame_id = map_frame;
      transform.child_frame_id = world_frame;
      broadcaster.sendTransform(transform);
      aligned = true;
      ROS_INFO("%s aligned to %s at %.3f s: %s -> %s published", groundtruth_frame.c_str(), camera_frame.c_str(),
               estimate.header.stamp.toSec(), map_frame.c_str(), world_frame.c_str());
    }
    catch (const tf2::TransformException&)
    {
      // Not both in tf yet (or a bag without ground truth): keep waiting, quietly.
    }
  });
  ros::spin();
  return 0;
}
