#include "fault_bag_writer.h"

#include <algorithm>

#include <std_msgs/String.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/ros/simulated_frame_messages.h>

namespace kinect_mapping
{
namespace make_fault_bag
{
FaultBagWriter::FaultBagWriter(const WriterSettings& settings, const std::string& path)
  : settings_(settings), scene_(makeIndoorRoom(settings.seed))
{
  // Fault bags keep the basic model: they exercise fault handling, not the sensor.
  camera_.noise_model = settings.noise ? NoiseModel::basic : NoiseModel::ideal;
  camera_.seed = static_cast<unsigned>(settings.seed);
  bag_.open(path, rosbag::bagmode::Write);
}

ros::Time FaultBagWriter::stampOf(double path_time) const { return microsecondStamp(1000.0 + path_time + offset_); }

RenderedFrame FaultBagWriter::render(const Isometry& T_world_camera)
{
  return renderFrame(scene_, T_world_camera, camera_, frame_index_++);
}

RenderedFrame FaultBagWriter::render(const Isometry& T_world_camera, unsigned frame_index) const
{
  return renderFrame(scene_, T_world_camera, camera_, frame_index);
}

RenderedFrame FaultBagWriter::blank() const
{
  RenderedFrame frame;
  frame.width = camera_.intrinsics.width;
  frame.height = camera_.intrinsics.height;
  frame.depth_mm.assign(static_cast<size_t>(frame.width) * frame.height, 0);
  frame.rgb.assign(3 * frame.depth_mm.size(), 0);
  return frame;
}

RenderedFrame FaultBagWriter::renderWall(const Isometry& T_world_camera, double distance, unsigned frame_index) const
{
  // A thin slab facing the camera, far wider than the field of view: its near face is the wall.
  constexpr double kHalfThickness = 0.05;
  SceneBox wall;
  wall.rotation = T_world_camera.linear();
  wall.center = T_world_camera * Eigen::Vector3d(0.0, 0.0, distance + kHalfThickness);
  wall.half_extents = Eigen::Vector3d(50.0, 50.0, kHalfThickness);
  wall.look.pattern = SurfacePattern::kPlain;
  SimulatedScene scene;
  scene.boxes.push_back(wall);
  scene.texture_seed = scene_.texture_seed;
  return renderFrame(scene, T_world_camera, camera_, frame_index);
}

std_msgs::Header FaultBagWriter::header(const ros::Time& stamp) const
{
  std_msgs::Header h;
  h.stamp = stamp;
  h.frame_id = settings_.frame_id;
  return h;
}

sensor_msgs::CameraInfoPtr FaultBagWriter::info(const std_msgs::Header& h) const
{
  return toCameraInfo(camera_.intrinsics, h);
}

void FaultBagWriter::write(const std::string& name, const std::string& expect, const std::string& warning,
                           const sensor_msgs::ImagePtr& image, const sensor_msgs::CameraInfoPtr& info,
                           const Isometry* truth)
{
  std_msgs::String fault;
  fault.data = name + ";" + expect + ";" + warning;
  bag_.write("/fault", next(), fault);
  if (truth)
  {
    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(tf2::eigenToTransform(*truth));
    tf.transforms.back().header.stamp = image->header.stamp;
    tf.transforms.back().header.frame_id = "world";
    tf.transforms.back().child_frame_id = "camera_groundtruth";
    bag_.write("/tf", next(), tf);
  }
  bag_.write("/camera/depth/camera_info", next(), info);
  bag_.write("/camera/depth/image_raw", next(), image);
  ++frames_;
}

void FaultBagWriter::writePath(const std::string& name, const std::string& expect, const std::string& warning,
                               double t, const Isometry* pose)
{
  const Isometry truth = pose ? *pose : scriptedCameraPose(t);
  const RenderedFrame frame = render(truth);
  const std_msgs::Header h = header(stampOf(t));
  write(name, expect, warning, toDepthMessage(frame, h), info(h), &truth);
}

void FaultBagWriter::receiveAt(double seconds) { bag_time_ = std::max(bag_time_, seconds - 0.001); }

ros::Time FaultBagWriter::next()
{
  bag_time_ += 0.001;
  return ros::Time(bag_time_);
}
}  // namespace make_fault_bag
}  // namespace kinect_mapping
