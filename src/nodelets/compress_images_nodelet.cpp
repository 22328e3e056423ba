// The camera's images as image_transport's compressed plugins publish them, for record.launch
// compressed:=true: <depth_image> as <depth_image>/compressedDepth (PNG, 16UC1 exact, 32FC1
// quantized inverse depth) and <rgb_image> as <rgb_image>/compressed (JPEG), each encoded only
// while someone subscribes to it.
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
class CompressImagesNodelet : public nodelet::Nodelet
{
  using Relay = ImageRelay<sensor_msgs::Image, sensor_msgs::CompressedImage>;

  void onInit() override
  {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    const std::string depth = pnh.param<std::string>("depth_image", "camera/depth/image_raw");
    const std::string rgb = pnh.param<std::string>("rgb_image", "camera/rgb/image_raw");
    // PNG level 3 keeps up with 30 frames/s on one core; 9 (image_transport's default) saves a few percent more.
    depth_settings_.png_level = pnh.param("png_level", 3);
    depth_settings_.depth_max = pnh.param("depth_max", depth_settings_.depth_max);
    jpeg_quality_ = pnh.param("jpeg_quality", 90);
    if (depth_settings_.png_level < 0 || depth_settings_.png_level > 9 || !(depth_settings_.depth_max > 0.0))
    {
      NODELET_ERROR("png_level must be 0-9 and depth_max > 0 (got %d, %g): using 3 and 10", depth_settings_.png_level,
                    depth_settings_.depth_max);
      depth_settings_ = DepthCompression{};
      depth_settings_.png_level = 3;
    }
    if (jpeg_quality_ < 1 || jpeg_quality_ > 100)
    {
      NODELET_ERROR("jpeg_quality must be 1-100 (got %d): using 90", jpeg_quality_);
      jpeg_quality_ = 90;
    }
    depth_ = std::make_unique<Relay>(nh, depth, depth + "/compressedDepth",
                                     [this](const sensor_msgs::Image& image) {
                                       return encodeCompressedDepth(image, depth_settings_);
                                     },
                                     "depth image");
    rgb_ = std::make_unique<Relay>(
        nh, rgb, rgb + "/compressed",
        [this](const sensor_msgs::Image& image) { return encodeCompressedColor(image, "jpeg", jpeg_quality_); },
        "color image");
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), getPrivateNodeHandle(), getName(),
                                                        depth_->input());
    diagnostics_->add("depth images", depth_->monitor());
    diagnostics_->add("color images", rgb_->monitor());
    NODELET_INFO("encoding %s onto %s and %s onto %s while they have subscribers", depth_->input().c_str(),
                 depth_->output().c_str(), rgb_->input().c_str(), rgb_->output().c_str());
  }

  DepthCompression depth_settings_;
  int jpeg_quality_ = 90;
  std::unique_ptr<Relay> depth_, rgb_;
  std::unique_ptr<NodeletDiagnostics> diagnostics_;  // after the relays: destroyed first
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::CompressImagesNodelet, nodelet::Nodelet)
