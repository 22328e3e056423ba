#pragma once
// sensor_msgs images and camera_info as the core reads them, through cv_bridge (which checks an
// image's size against its step and data, and swaps the bytes of big-endian ones). OpenCV's
// headers stay in the .cpp: a view keeps what it needs alive in a type-erased `storage`.
#include <memory>
#include <string>

#include <cstddef>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>

#include <kinect_mapping/depth_to_cloud.h>

namespace kinect_mapping
{
/// Keeps a view's pixels alive when they are not the message's own (a converted copy).
using ImageStorage = std::shared_ptr<const void>;

/// `depth` (16UC1 or mono16 millimetres, 32FC1 metres; either byte order) as the core's view,
/// sharing the message's pixels when it can. Empty on success, else why the image is unusable.
std::string toDepthImageView(const sensor_msgs::Image& depth, DepthImageView* view, ImageStorage* storage);

/// `color` in any encoding cv_bridge converts to rgb8 (rgb8 and bgr8 are shared, rgba8, mono8,
/// bayer and 16-bit ones converted). Empty on success, else why it is unusable.
std::string toColorImageView(const sensor_msgs::Image& color, ColorImageView* view, ImageStorage* storage);

/// A new image message of `encoding` (a sensor_msgs::image_encodings name) holding a copy of
/// `height` rows of `data`, `step` bytes apart (cv_bridge's CvImage).
sensor_msgs::ImagePtr toImageMessage(const std_msgs::Header& header, const std::string& encoding, int width,
                                     int height, const void* data, size_t step);

/// The pinhole intrinsics of K (distortion is not modelled: Kinect depth is undistorted enough).
CameraIntrinsics toIntrinsics(const sensor_msgs::CameraInfo& info);

/// The organized cloud of `depth` through `info`'s intrinsics, in the image's header (its frame id
/// without a leading slash, which tf2 rejects and the 2011 TUM RGB-D bags still have). Colored
/// from `color` when it is given and usable, else `color_problem` (when given) says why not. Null
/// with `error` when the depth image cannot be used.
Cloud::Ptr toCloud(const sensor_msgs::Image& depth, const sensor_msgs::CameraInfo& info,
                   const DepthToCloudSettings& settings, const sensor_msgs::Image* color, std::string* error,
                   std::string* color_problem = nullptr);
}  // namespace kinect_mapping
