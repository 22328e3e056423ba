#pragma once
// depth_to_cloud's inputs: image_transport's CameraSubscriber pairs each depth image with the
// camera_info of its own stamp, a message_filters cache holds the registered color images, and
// subscriptions beside the CameraSubscriber's (on the same connections) see every image and
// camera_info arrive, for the rate on /diagnostics and the warnings about images it dropped.
#include <cmath>
#include <functional>
#include <memory>
#include <string>

#include <image_transport/camera_common.h>
#include <image_transport/image_transport.h>
#include <image_transport/subscriber_filter.h>
#include <message_filters/cache.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "unpaired_images.h"

namespace kinect_mapping
{
class DepthInputs
{
public:
  /// A depth image, its camera_info and the color image nearest in time (null without one).
  using Frame = std::function<void(const sensor_msgs::ImageConstPtr&, const sensor_msgs::CameraInfoConstPtr&,
                                   const sensor_msgs::ImageConstPtr&)>;
  /// Every depth image as it arrives.
  using Arrival = std::function<void()>;
  /// A depth image dropped unpaired: the kind of reason (to throttle by) and the reason.
  using Lost = std::function<void(const std::string&, const std::string&)>;

  /// On `nh`'s topics depth/image, depth/camera_info and (`use_color`) rgb/image, raw; ~image_transport of
  /// `private_nh` may choose another transport.
  DepthInputs(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh, int queue_size, bool use_color,
              double max_color_delay, Frame frame, Arrival arrival, Lost lost)
    : nh_(nh), private_nh_(private_nh), queue_size_(std::max(queue_size, 1)), use_color_(use_color),
      max_color_delay_(max_color_delay), frame_(std::move(frame)), arrival_(std::move(arrival)),
      lost_(std::move(lost)), unpaired_(queue_size_), depth_topic_(nh_.resolveName("depth/image")),
      info_topic_(nh_.resolveName("depth/camera_info"))
  {
    // CameraSubscriber takes the camera_info beside the image (the image's namespace/camera_info):
    // remapping that name to depth/camera_info keeps the two remappable apart, as the launch files do.
    ros::NodeHandle camera_nh(nh_, "", {{image_transport::getCameraInfoTopic(depth_topic_), info_topic_}});
    transport_ = std::make_unique<image_transport::ImageTransport>(camera_nh);
    colors_.connectInput(color_filter_);
  }

  const std::string& depthTopic() const { return depth_topic_; }
  const std::string& infoTopic() const { return info_topic_; }
  bool subscribed() const { return static_cast<bool>(camera_sub_); }
  bool usesColor() const { return use_color_; }

  void subscribe()
  {
    const image_transport::TransportHints hints("raw", ros::TransportHints(), private_nh_);
    // Before the CameraSubscriber: an image's arrival is seen before its pair, mostly.
    arrivals_sub_ = nh_.subscribe("depth/image", queue_size_, &DepthInputs::imageArrived, this);
    info_arrivals_sub_ = nh_.subscribe("depth/camera_info", queue_size_, &DepthInputs::infoArrived, this);
    camera_sub_ = transport_->subscribeCamera("depth/image", queue_size_, &DepthInputs::paired, this, hints);
    if (use_color_) color_filter_.subscribe(*transport_, "rgb/image", queue_size_, hints);
  }

  void shutdown()
  {
    camera_sub_.shutdown();
    arrivals_sub_.shutdown();
    info_arrivals_sub_.shutdown();
    color_filter_.unsubscribe();
    unpaired_.clear();
  }

private:
  void imageArrived(const sensor_msgs::ImageConstPtr& depth)
  {
    arrival_();
    for (const ros::Time& stamp : unpaired_.imageArrived(depth->header.stamp)) warnLost(stamp);
  }

  void infoArrived(const sensor_msgs::CameraInfoConstPtr& info) { unpaired_.infoArrived(info->header.stamp); }

  void paired(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr& info)
  {
    for (const ros::Time& stamp : unpaired_.paired(depth->header.stamp)) warnLost(stamp);
    frame_(depth, info, use_color_ ? colorNear(depth->header.stamp) : nullptr);
  }

  void warnLost(const ros::Time& stamp)
  {
    std::string kind;
    const std::string reason = unpaired_.reason(stamp, info_topic_, &kind);
    lost_(kind, reason);
  }

  // The color image nearest in time to `stamp`, if one is within max_color_delay.
  sensor_msgs::ImageConstPtr colorNear(const ros::Time& stamp) const
  {
    const ros::Duration delay(max_color_delay_);
    const ros::Time start = stamp.toSec() > max_color_delay_ ? stamp - delay : ros::Time(0);
    sensor_msgs::ImageConstPtr best;
    const auto away = [&](const sensor_msgs::ImageConstPtr& image) { return std::abs((image->header.stamp - stamp).toSec()); };
    for (const auto& color : colors_.getInterval(start, stamp + delay))
      if (!best || away(color) < away(best)) best = color;
    return best;
  }

  ros::NodeHandle nh_, private_nh_;
  const int queue_size_;
  const bool use_color_;
  const double max_color_delay_;
  Frame frame_;
  Arrival arrival_;
  Lost lost_;
  UnpairedImages unpaired_;
  const std::string depth_topic_, info_topic_;
  std::unique_ptr<image_transport::ImageTransport> transport_;
  image_transport::CameraSubscriber camera_sub_;
  ros::Subscriber arrivals_sub_, info_arrivals_sub_;
  image_transport::SubscriberFilter color_filter_;
  message_filters::Cache<sensor_msgs::Image> colors_{10};
};
}  // namespace kinect_mapping
