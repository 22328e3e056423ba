#pragma once
// The bag's messages: camera_info, depth and color images, ground-truth transforms.
#include <string>

#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/trajectory.h>

#include "camera.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
/// Registered depth: the same intrinsics for depth and color, no distortion.
sensor_msgs::CameraInfo makeCameraInfo(const Camera& camera, int width, int height, const std_msgs::Header& header);

/// 32FC1 metres with NaN for no reading, or 16UC1 millimetres with 0.
sensor_msgs::ImagePtr makeDepthImage(const Image16& raw, const Camera& camera, const std::string& encoding,
                                     const std_msgs::Header& header);

/// rgb8.
sensor_msgs::ImagePtr makeColorImage(const Image8& rgb, const std_msgs::Header& header);

/// `pose` as the transform parent -> child at its stamp.
geometry_msgs::TransformStamped makeTransform(const StampedPose& pose, const std::string& parent,
                                              const std::string& child);
}  // namespace tum_to_bag
}  // namespace kinect_mapping
