#include <kinect_mapping/ros/image_conversions.h>

#include <cv_bridge/cv_bridge.h>
#include <pcl_conversions/pcl_conversions.h>
#include <sensor_msgs/image_encodings.h>

namespace kinect_mapping
{
namespace enc = sensor_msgs::image_encodings;

std::string toDepthImageView(const sensor_msgs::Image& depth, DepthImageView* view, ImageStorage* storage)
{
  DepthEncoding encoding;
  if (depth.encoding == enc::TYPE_16UC1 || depth.encoding == enc::MONO16)
    encoding = DepthEncoding::Millimetres16;
  else if (depth.encoding == enc::TYPE_32FC1)
    encoding = DepthEncoding::Metres32;
  else
    return "Unsupported depth encoding '" + depth.encoding + "' (expected 16UC1 or 32FC1)";
  cv_bridge::CvImageConstPtr image;
  try
  {
    image = cv_bridge::toCvShare(depth, nullptr);
  }
  catch (const cv_bridge::Exception& error)
  {
    return std::string("Malformed depth image: ") + error.what();
  }
  *view = DepthImageView{image->image.data, image->image.cols, image->image.rows, static_cast<int>(image->image.step),
                         encoding};
  *storage = std::shared_ptr<const void>(image.get(), [image](const void*) {});
  return {};
}

std::string toColorImageView(const sensor_msgs::Image& color, ColorImageView* view, ImageStorage* storage)
{
  const bool bgr = color.encoding == enc::BGR8;
  cv_bridge::CvImageConstPtr image;
  try
  {
    image = cv_bridge::toCvShare(color, nullptr, bgr ? enc::BGR8 : enc::RGB8);
  }
  catch (const cv_bridge::Exception& error)
  {
    return "color image of encoding '" + color.encoding + "' not usable: " + error.what();
  }
  *view = ColorImageView{image->image.data, image->image.cols, image->image.rows, static_cast<int>(image->image.step),
                         bgr};
  *storage = std::shared_ptr<const void>(image.get(), [image](const void*) {});
  return {};
}

sensor_msgs::ImagePtr toImageMessage(const std_msgs::Header& header, const std::string& encoding, int width,
                                     int height, const void* data, size_t step)
{
  const cv::Mat pixels(height, width, cv_bridge::getCvType(encoding), const_cast<void*>(data), step);
  return cv_bridge::CvImage(header, encoding, pixels).toImageMsg();
}

CameraIntrinsics toIntrinsics(const sensor_msgs::CameraInfo& info)
{
  CameraIntrinsics intrinsics;
  intrinsics.width = static_cast<int>(info.width);
  intrinsics.height = static_cast<int>(info.height);
  intrinsics.fx = info.K[0];
  intrinsics.fy = info.K[4];
  intrinsics.cx = info.K[2];
  intrinsics.cy = info.K[5];
  return intrinsics;
}
Cloud::Ptr toCloud(const sensor_msgs::Image& depth, const sensor_msgs::CameraInfo& info,
                   const DepthToCloudSettings& settings, const sensor_msgs::Image* color, std::string* error,
                   std::string* color_problem)
{
  DepthImageView view;
  ImageStorage depth_pixels, color_pixels;
  *error = toDepthImageView(depth, &view, &depth_pixels);
  if (!error->empty()) return nullptr;
  ColorImageView color_view;
  const std::string problem = color ? toColorImageView(*color, &color_view, &color_pixels) : "no color image";
  if (color_problem) *color_problem = problem;
  Cloud::Ptr cloud = depthToCloud(view, toIntrinsics(info), settings, problem.empty() ? &color_view : nullptr, error);
  if (!cloud) return nullptr;
  pcl_conversions::toPCL(depth.header, cloud->header);
  if (!cloud->header.frame_id.empty() && cloud->header.frame_id[0] == '/') cloud->header.frame_id.erase(0, 1);
  return cloud;
}
}  // namespace kinect_mapping
