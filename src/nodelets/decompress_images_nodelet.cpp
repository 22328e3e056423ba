// The raw images of a bag recorded with image_transport's compressed plugins, for the chain:
// <depth_image>/compressedDepth and <rgb_image>/compressed (sensor_msgs/CompressedImage) decoded
// onto <depth_image> and <rgb_image>, each only while someone subscribes to it.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <kinect_mapping/ros/compressed_images.h>
#include "image_relay.h"

namespace kinect_mapping
{
class DecompressImagesNodelet : public nodelet::Nodelet
{
  using Relay = ImageRelay<sensor_msgs::CompressedImage, sensor_msgs::Image>;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    const std::string depth = getPrivateNodeHandle().param<std::string>("depth_image", "camera/depth/image_raw");
    const std::string rgb = getPrivateNodeHandle().param<std::string>("rgb_image", "camera/rgb/image_raw");
    depth_ = std::make_unique<Relay>(nh, depth + "/compressedDepth", depth, decode, "compressed depth image");
    rgb_ = std::make_unique<Relay>(nh, rgb + "/compressed", rgb, decode, "compressed color image");
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), getPrivateNodeHandle(), getName(),
                                                        depth_->input());
    diagnostics_->add("depth images", depth_->monitor());
    diagnostics_->add("color images", rgb_->monitor());
    NODELET_INFO("decoding %s onto %s and %s onto %s while they have subscribers", depth_->input().c_str(),
                 depth_->output().c_str(), rgb_->input().c_str(), rgb_->output().c_str());
  }

  static sensor_msgs::ImagePtr decode(const sensor_msgs::CompressedImage& message)
  {
    return decodeCompressedImage(message);
  }

  std::unique_ptr<Relay> depth_, rgb_;
  std::unique_ptr<NodeletDiagnostics> diagnostics_;  // after the relays: destroyed first
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DecompressImagesNodelet, nodelet::Nodelet)
