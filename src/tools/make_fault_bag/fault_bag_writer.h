#pragma once
// The fault bag's writer: the simulated Kinect in the indoor room, and the bag's layout (a /fault
// announcement, the ground truth on /tf, camera_info and the depth image for each frame).
#include <string>

#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <kinect_mapping/sim/simulated_scene.h>

namespace kinect_mapping
{
namespace make_fault_bag
{
/// What every fault bag shares, whichever faults it holds.
struct WriterSettings
{
  std::string frame_id = "camera_depth_optical_frame";
  long seed = 1;
  bool noise = true;
};

class FaultBagWriter
{
public:
  FaultBagWriter(const WriterSettings& settings, const std::string& path);

  void close() { bag_.close(); }

  /// The fixed script's path frame `k`: the path sampled at 15 Hz (every second frame of the
  /// 30 Hz camera).
  double pathTime(int k) const { return k / 15.0; }
  /// The stamp of path time `path_time` (s): whole microseconds from 1000 s, plus the jumps so far.
  ros::Time stampOf(double path_time) const;

  /// A render with the next noise sample.
  RenderedFrame render(const Isometry& T_world_camera);
  /// A render with noise sample `frame_index`, so that a frame's noise does not depend on the
  /// frames written before it.
  RenderedFrame render(const Isometry& T_world_camera, unsigned frame_index) const;
  /// A frame without a single reading (all-zero depth).
  RenderedFrame blank() const;
  /// What the camera sees at `T_world_camera` when a flat wall fills its view `distance` m ahead,
  /// perpendicular to the optical axis (the camera's noise model applied as to any render).
  RenderedFrame renderWall(const Isometry& T_world_camera, double distance, unsigned frame_index) const;

  /// The header of a frame at `stamp`.
  std_msgs::Header header(const ros::Time& stamp) const;
  sensor_msgs::CameraInfoPtr info(const std_msgs::Header& h) const;

  /// Writes one frame: its /fault announcement, camera_info, the image and (for a path frame) its
  /// ground truth, stamped as the image.
  void write(const std::string& name, const std::string& expect, const std::string& warning,
             const sensor_msgs::ImagePtr& image, const sensor_msgs::CameraInfoPtr& info, const Isometry* truth);

  /// A path frame at path time `t` (s), rendered from `T_world_camera` (the path's pose by default).
  void writePath(const std::string& name, const std::string& expect, const std::string& warning, double t,
                 const Isometry* pose = nullptr);

  /// The messages written next are received no earlier than `seconds` (bag time).
  void receiveAt(double seconds);
  void jumpForward(double seconds) { offset_ += seconds; }
  size_t frames() const { return frames_; }

private:
  // Message times only ever increase, a millisecond apart.
  ros::Time next();

  WriterSettings settings_;
  SimulatedScene scene_;
  SimulatedCameraSettings camera_;
  rosbag::Bag bag_;
  double bag_time_ = 1.0;
  double offset_ = 0.0;
  unsigned frame_index_ = 0;
  size_t frames_ = 0;
};
}  // namespace make_fault_bag
}  // namespace kinect_mapping
