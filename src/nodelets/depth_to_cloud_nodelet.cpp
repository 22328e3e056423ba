// Depth image + camera_info (+ registered color) -> organized cloud, subscribing only while the
// cloud has subscribers (depth_image_proc's pattern).
#include <deque>
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "ros_parameters.h"

namespace kinect_mapping
{
class DepthToCloudNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    for (const std::string& problem : readDepthToCloudSettings(RosParameters(pnh), &settings_))
      NODELET_ERROR("%s", problem.c_str());
    pnh.param("use_color", use_color_, false);
    pnh.param("max_color_delay", max_color_delay_, 0.02);
    pnh.param("queue_size", queue_size_, 5);

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&DepthToCloudNodelet::connectCallback, this);
    cloud_pub_ = getNodeHandle().advertise<Cloud>("cloud", 2, connect, connect);
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    ros::NodeHandle& nh = getNodeHandle();
    if (cloud_pub_.getNumSubscribers() == 0)
    {
      depth_sub_.shutdown();
      info_sub_.shutdown();
      color_sub_.shutdown();
    }
    else if (!depth_sub_)
    {
      info_sub_ = nh.subscribe("depth/camera_info", 2, &DepthToCloudNodelet::infoCallback, this);
      depth_sub_ = nh.subscribe("depth/image", queue_size_, &DepthToCloudNodelet::depthCallback, this);
      if (use_color_) color_sub_ = nh.subscribe("rgb/image", queue_size_, &DepthToCloudNodelet::colorCallback, this);
    }
  }

  void infoCallback(const sensor_msgs::CameraInfoConstPtr& info)
  {
    std::lock_guard<std::mutex> lock(data_mutex_);
    info_ = info;
  }

  void colorCallback(const sensor_msgs::ImageConstPtr& color)
  {
    std::lock_guard<std::mutex> lock(data_mutex_);
    colors_.push_back(color);
    while (colors_.size() > 10) colors_.pop_front();
  }

  // The color image nearest in time to `stamp`, if one is close enough.
  sensor_msgs::ImageConstPtr colorNear(const ros::Time& stamp)
  {
    sensor_msgs::ImageConstPtr best;
    double best_delay = max_color_delay_;
    for (const auto& color : colors_)
    {
      const double delay = std::abs((color->header.stamp - stamp).toSec());
      if (delay <= best_delay) best = color, best_delay = delay;
    }
    return best;
  }

  void depthCallback(const sensor_msgs::ImageConstPtr& depth)
  {
    namespace enc = sensor_msgs::image_encodings;
    sensor_msgs::CameraInfoConstPtr info;
    sensor_msgs::ImageConstPtr color;
    {
      std::lock_guard<std::mutex> lock(data_mutex_);
      info = info_;
      if (use_color_) color = colorNear(depth->header.stamp);
    }
    if (!info)
    {
      NODELET_WARN_THROTTLE(5, "No camera_info received yet on %s: skipping depth images",
                            getNodeHandle().resolveName("depth/camera_info").c_str());
      return;
    }
    DepthImageView view{depth->data.data(), static_cast<int>(depth->width), static_cast<int>(depth->height),
                        static_cast<int>(depth->step)};
    if (depth->encoding == enc::TYPE_16UC1 || depth->encoding == enc::MONO16)
      view.encoding = DepthEncoding::Millimetres16;
    else if (depth->encoding == enc::TYPE_32FC1)
      view.encoding = DepthEncoding::Metres32;
    else
    {
      NODELET_WARN_THROTTLE(5, "Unsupported depth encoding '%s' (expected 16UC1 or 32FC1): skipping",
                            depth->encoding.c_str());
      return;
    }
    if (depth->is_bigendian)
    {
      NODELET_WARN_THROTTLE(5, "Big-endian depth images are not supported: skipping");
      return;
    }
    if (depth->data.size() < static_cast<size_t>(depth->step) * depth->height)
    {
      NODELET_WARN_THROTTLE(5, "Depth image holds fewer bytes than step x height: skipping");
      return;
    }

    CameraIntrinsics intrinsics;
    intrinsics.width = info->width;
    intrinsics.height = info->height;
    intrinsics.fx = info->K[0];
    intrinsics.fy = info->K[4];
    intrinsics.cx = info->K[2];
    intrinsics.cy = info->K[5];

    ColorImageView color_view;
    const bool color_ok = color && (color->encoding == enc::RGB8 || color->encoding == enc::BGR8) &&
                          color->data.size() >= static_cast<size_t>(color->step) * color->height;
    if (color_ok)
      color_view = ColorImageView{color->data.data(), static_cast<int>(color->width),
                                  static_cast<int>(color->height), static_cast<int>(color->step),
                                  color->encoding == enc::BGR8};
    else if (use_color_)
      NODELET_WARN_THROTTLE(10, "No rgb8/bgr8 color image within %.3f s of the depth image: cloud without color",
                            max_color_delay_);

    std::string error;
    Cloud::Ptr cloud = depthToCloud(view, intrinsics, settings_, color_ok ? &color_view : nullptr, &error);
    if (!cloud)
    {
      NODELET_WARN_THROTTLE(5, "Skipping depth image: %s", error.c_str());
      return;
    }
    pcl_conversions::toPCL(depth->header, cloud->header);
    // tf2 rejects frame ids with a leading slash, which the 2011 TUM RGB-D bags still use.
    if (!cloud->header.frame_id.empty() && cloud->header.frame_id[0] == '/') cloud->header.frame_id.erase(0, 1);
    cloud_pub_.publish(toBoost(cloud));
  }

  DepthToCloudSettings settings_;
  bool use_color_ = false;
  double max_color_delay_ = 0.02;
  int queue_size_ = 5;

  std::mutex connect_mutex_;
  ros::Publisher cloud_pub_;
  ros::Subscriber depth_sub_, info_sub_, color_sub_;

  std::mutex data_mutex_;
  sensor_msgs::CameraInfoConstPtr info_;
  std::deque<sensor_msgs::ImageConstPtr> colors_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DepthToCloudNodelet, nodelet::Nodelet)
