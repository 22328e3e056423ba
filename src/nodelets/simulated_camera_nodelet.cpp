// A simulated Kinect v1 in a procedurally built room, publishing what openni2_launch publishes,
// plus the ground-truth pose as tf: the data source when no camera is attached.
#include <atomic>
#include <memory>
#include <mutex>

#include <geometry_msgs/TransformStamped.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>

#include <kinect_mapping/sim/simulated_scene.h>

#include <kinect_mapping/ros/simulated_frame_messages.h>
#include "nodelet_diagnostics.h"
#include "static_transforms.h"

namespace kinect_mapping
{
class SimulatedCameraNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    int seed = 1;
    pnh.param("rate", settings_.rate_hz, settings_.rate_hz);
    pnh.param("seed", seed, seed);
    readSensorParameters(pnh);
    pnh.param("loop", loop_, true);
    pnh.param<std::string>("frame_id", frame_id_, "camera_rgb_optical_frame");
    pnh.param<std::string>("world_frame", world_frame_, "world");
    pnh.param<std::string>("groundtruth_frame", groundtruth_frame_, "camera_groundtruth");
    pnh.param<std::string>("align_groundtruth_to", align_to_, "map");
    pnh.param<std::string>("base_frame", base_frame_, "base_link");
    if (!(settings_.rate_hz > 0.0 && settings_.rate_hz <= 1000.0))
    {
      NODELET_ERROR("~rate must be in (0, 1000] Hz, got %f: using 30", settings_.rate_hz);
      settings_.rate_hz = 30.0;
    }
    settings_.seed = static_cast<unsigned>(seed);
    scene_ = makeIndoorRoom(settings_.seed);

    depth_pub_ = nh.advertise<sensor_msgs::Image>("depth/image_raw", 2);
    depth_info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("depth/camera_info", 2);
    color_pub_ = nh.advertise<sensor_msgs::Image>("rgb/image_rect_color", 2);
    color_info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("rgb/camera_info", 2);

    if (!align_to_.empty())
    {
      // The estimate's base starts at the identity in the map frame, the camera at its mount on
      // the base: put the world where that makes the ground truth start on top of the camera. The
      // mount comes from tf; without one (after a few seconds) the camera is the base.
      static_transforms_ = std::make_unique<StaticTransforms>(getMTNodeHandle());
      const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(5.0);
      align_timer_ = nh.createWallTimer(ros::WallDuration(0.1), [this, give_up](const ros::WallTimerEvent&) {
        Isometry T_base_camera = Isometry::Identity();
        const bool mounted = static_transforms_->lookup(base_frame_, frame_id_, &T_base_camera);
        if (!mounted && ros::WallTime::now() < give_up) return;
        geometry_msgs::TransformStamped T_map_world =
            tf2::eigenToTransform(T_base_camera * pathPose(0.0).inverse());
        T_map_world.header.stamp = ros::Time::now();
        T_map_world.header.frame_id = align_to_;
        T_map_world.child_frame_id = world_frame_;
        static_broadcaster_.sendTransform(T_map_world);
        align_timer_.stop();
      });
    }
    timer_ = nh.createWallTimer(ros::WallDuration(1.0 / settings_.rate_hz), &SimulatedCameraNodelet::tick, this);

    output_.setTopic(depth_pub_.getTopic());
    output_.watch(false);
    diagnostics_ = std::make_unique<NodeletDiagnostics>(
        getMTNodeHandle(), pnh, getName(),
        std::string("simulated Kinect v1, seed ") + std::to_string(seed) + ", noise model " +
            noiseModelName(settings_.noise_model) + ", path " + simulatedPathName(path_));
    diagnostics_->add("camera", [this, rate = settings_.rate_hz](DiagnosticStatus& status) {
      output_.report(status);
      if (complete_) status.summary(DiagnosticStatus::OK, "the path is complete (loop is off): no more frames");
      status.add("target_rate", formatSeconds(rate));
    });
  }

  // ~noise_model, ~path and the deprecated ~noise.
  void readSensorParameters(ros::NodeHandle& pnh)
  {
    std::string model = noiseModelName(settings_.noise_model);
    const bool model_given = pnh.getParam("noise_model", model);
    bool noise = true;
    if (pnh.getParam("noise", noise))
    {
      if (!noise && !model_given)
      {
        NODELET_WARN("~noise is deprecated: ~noise false is ~noise_model ideal, which it now sets");
        model = "ideal";
      }
      else
        NODELET_WARN("~noise is deprecated and ignored here: ~noise_model (%s) chooses the sensor model", model.c_str());
    }
    if (!parseNoiseModel(model, &settings_.noise_model))
      NODELET_ERROR("~noise_model must be ideal, basic or kinect, got '%s': using %s", model.c_str(),
                    noiseModelName(settings_.noise_model));
    std::string path = simulatedPathName(path_);
    pnh.param("path", path, path);
    if (!parseSimulatedPath(path, &path_))
      NODELET_ERROR("~path must be loop, desk_sweep or fast_rotation, got '%s': using %s", path.c_str(),
                    simulatedPathName(path_));
  }

  Isometry pathPose(double path_time) const { return simulatedCameraPose(path_, path_time, settings_.noise_model); }

  void tick(const ros::WallTimerEvent&)
  {
    const double path_time = frame_index_ / settings_.rate_hz;
    if (!loop_ && path_time > simulatedPathDuration(path_))
    {
      NODELET_INFO_ONCE("The simulated path is complete (loop is off): no more frames");
      complete_ = true;
      return;
    }
    // The stamp's pose: the middle row's under a rolling shutter.
    const Isometry T_world_camera = pathPose(path_time);
    std_msgs::Header header;
    header.stamp = microsecondStamp(ros::Time::now().toSec());
    header.frame_id = frame_id_;
    if (!(header.stamp > last_stamp_)) return;  // a paused or slow simulated clock
    last_stamp_ = header.stamp;

    geometry_msgs::TransformStamped truth = tf2::eigenToTransform(T_world_camera);
    truth.header.stamp = header.stamp;
    truth.header.frame_id = world_frame_;
    truth.child_frame_id = groundtruth_frame_;
    tf_broadcaster_.sendTransform(truth);

    const bool wanted = depth_pub_.getNumSubscribers() + color_pub_.getNumSubscribers() > 0;
    output_.watch(wanted);
    if (wanted)
    {
      renderFrame(
          scene_, [this, path_time](double offset) { return pathPose(path_time + offset); }, settings_, frame_index_,
          &frame_);
      const RenderedFrame& frame = frame_;
      const auto info = toCameraInfo(settings_.intrinsics, header);
      depth_info_pub_.publish(info);
      color_info_pub_.publish(info);
      if (color_pub_.getNumSubscribers() > 0) color_pub_.publish(toColorMessage(frame, header));
      depth_pub_.publish(toDepthMessage(frame, header));
      output_.received();
    }
    ++frame_index_;
  }

  SimulatedCameraSettings settings_;
  SimulatedScene scene_;
  SimulatedPath path_ = SimulatedPath::loop;
  RenderedFrame frame_;
  bool loop_ = true;
  std::string frame_id_, world_frame_, groundtruth_frame_, align_to_, base_frame_;
  std::unique_ptr<StaticTransforms> static_transforms_;
  ros::WallTimer align_timer_;
  unsigned frame_index_ = 0;
  ros::Time last_stamp_;
  // Before the timer, whose callback uses them.
  RateMonitor output_{"output", "depth image"};
  std::atomic<bool> complete_{false};
  ros::Publisher depth_pub_, depth_info_pub_, color_pub_, color_info_pub_;
  ros::WallTimer timer_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  tf2_ros::StaticTransformBroadcaster static_broadcaster_;
  // Last, so that it stops first: its task uses the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::SimulatedCameraNodelet, nodelet::Nodelet)
