// Publishes the static part of the REP-105 tree, base_link -> camera_link -> the depth and color
// optical frames, as one latched /tf_static message from its own process (what tf2_ros's
// static_transform_publisher does, which Debian does not ship). Its own process: roscpp latches
// one message per topic and process, so a second static broadcaster in the nodelet manager (the
// simulated camera's) would hide these from late subscribers.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/types.h>
#include <kinect_mapping/xyz_ypr.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: rosrun kinect_mapping camera_frames [ROS remappings and _param:=value]\n"
    "Publishes base_frame -> camera_frame -> depth_optical_frame / rgb_optical_frame on /tf_static\n"
    "(latched) until shut down. Private parameters:\n"
    "  ~base_frame           base_link\n"
    "  ~camera_frame         camera_link\n"
    "  ~depth_optical_frame  camera_depth_optical_frame\n"
    "  ~rgb_optical_frame    camera_rgb_optical_frame\n"
    "  ~base_to_camera       \"x y z yaw pitch roll\" (m, rad) of camera_frame in base_frame;\n"
    "                        \"0 0 0 0 0 0\" (the default) makes the camera the base\n"
    "  ~camera_to_depth      \"x y z\" (m) of the depth optical frame in camera_frame (0 -0.02 0)\n"
    "  ~camera_to_rgb        \"x y z\" (m) of the color optical frame in camera_frame (0 -0.045 0)\n"
    "The optical frames are rotated as openni2_launch rotates them: z forward, x right, y down.\n";

// Space-separated numbers, exactly `count` of them.
bool parseNumbers(const std::string& text, size_t count, std::vector<double>* numbers)
{
  std::istringstream in(text);
  numbers->clear();
  double value;
  while (in >> value) numbers->push_back(value);
  return in.eof() && numbers->size() == count &&
         std::all_of(numbers->begin(), numbers->end(), [](double v) { return std::isfinite(v); });
}

geometry_msgs::TransformStamped stamped(const Isometry& T, const std::string& parent, const std::string& child)
{
  geometry_msgs::TransformStamped transform = tf2::eigenToTransform(T);
  transform.header.stamp = ros::Time::now();
  transform.header.frame_id = parent;
  transform.child_frame_id = child;
  return transform;
}

// Reads a "numbers" parameter; an invalid one is reported and replaced by its default.
std::vector<double> numbersParam(const ros::NodeHandle& pnh, const std::string& name, const std::string& fallback,
                                 size_t count)
{
  std::string text;
  pnh.param(name, text, fallback);
  std::vector<double> numbers;
  if (parseNumbers(text, count, &numbers)) return numbers;
  ROS_ERROR("~%s must be %zu numbers, got '%s': using '%s'", name.c_str(), count, text.c_str(), fallback.c_str());
  parseNumbers(fallback, count, &numbers);
  return numbers;
}
}  // namespace

int main(int argc, char** argv)
{
  if (printHelpIfAsked(argc, argv, kUsage)) return 0;
  ros::init(argc, argv, "camera_frames");
  ros::NodeHandle nh, pnh("~");
  std::string base_frame, camera_frame, depth_frame, rgb_frame;
  pnh.param<std::string>("base_frame", base_frame, "base_link");
  pnh.param<std::string>("camera_frame", camera_frame, "camera_link");
  pnh.param<std::string>("depth_optical_frame", depth_frame, "camera_depth_optical_frame");
  pnh.param<std::string>("rgb_optical_frame", rgb_frame, "camera_rgb_optical_frame");
  const std::vector<double> mount = numbersParam(pnh, "base_to_camera", "0 0 0 0 0 0", 6);
  const std::vector<double> depth = numbersParam(pnh, "camera_to_depth", "0 -0.02 0", 3);
  const std::vector<double> rgb = numbersParam(pnh, "camera_to_rgb", "0 -0.045 0", 3);

  const Isometry T_base_camera = fromXyzYpr(mount[0], mount[1], mount[2], mount[3], mount[4], mount[5]);
  // openni2_launch's optical_rotate, "0 0 0 -pi/2 0 -pi/2".
  const auto optical = [](const std::vector<double>& xyz) {
    return fromXyzYpr(xyz[0], xyz[1], xyz[2], -M_PI / 2, 0.0, -M_PI / 2);
  };
  tf2_msgs::TFMessage message;
  if (base_frame != camera_frame) message.transforms.push_back(stamped(T_base_camera, base_frame, camera_frame));
  message.transforms.push_back(stamped(optical(depth), camera_frame, depth_frame));
  if (rgb_frame != depth_frame) message.transforms.push_back(stamped(optical(rgb), camera_frame, rgb_frame));

  ros::Publisher publisher = nh.advertise<tf2_msgs::TFMessage>("/tf_static", 1, true);
  publisher.publish(message);
  for (const geometry_msgs::TransformStamped& t : message.transforms)
    ROS_INFO("%s -> %s: translation %.3f %.3f %.3f, rotation (xyzw) %.3f %.3f %.3f %.3f", t.header.frame_id.c_str(),
             t.child_frame_id.c_str(), t.transform.translation.x, t.transform.translation.y,
             t.transform.translation.z, t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
             t.transform.rotation.w);
  ros::spin();
  return 0;
}
