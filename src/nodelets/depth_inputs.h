#pragma once
// depth_to_cloud's inputs, as image_transport's CameraSubscriber is built: the depth image through
// an image_transport filter and its camera_info through a message_filters subscriber, paired by
// stamp in an ExactTime synchronizer. Built here rather than taken whole, for the synchronizer's
// drop signal: it names every image that went without the camera_info of its stamp (a pair of a
// later stamp went out first, or more than queue_size wait), which CameraSubscriber drops silently.
// A message_filters cache holds the registered color images.
#include <cmath>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <image_transport/image_transport.h>
#include <image_transport/subscriber_filter.h>
#include <message_filters/cache.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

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
    : nh_(nh), private_nh_(private_nh), transport_(nh), queue_size_(std::max(queue_size, 1)), use_color_(use_color),
      max_color_delay_(max_color_delay), frame_(std::move(frame)), arrival_(std::move(arrival)),
      lost_(std::move(lost)), depth_topic_(nh_.resolveName("depth/image")),
      info_topic_(nh_.resolveName("depth/camera_info"))
  {
    depth_filter_.registerCallback([this](const sensor_msgs::ImageConstPtr&) { arrival_(); });
    info_filter_.registerCallback([this](const sensor_msgs::CameraInfoConstPtr& info) {
      std::lock_guard<std::mutex> lock(info_mutex_);
      latest_info_ = info->header.stamp;
      any_info_ = true;
    });
    colors_.connectInput(color_filter_);
  }

  const std::string& depthTopic() const { return depth_topic_; }
  const std::string& infoTopic() const { return info_topic_; }
  bool subscribed() const { return static_cast<bool>(sync_); }
  bool usesColor() const { return use_color_; }

  void subscribe()
  {
    const image_transport::TransportHints hints("raw", ros::TransportHints(), private_nh_);
    // A synchronizer of its own each time: the pairs an earlier subscription left waiting go with it.
    sync_ = std::make_unique<Sync>(Policy(queue_size_), depth_filter_, info_filter_);
    sync_->registerCallback(&DepthInputs::paired, this);
    sync_->getPolicy()->registerDropCallback(&DepthInputs::dropped, this);
    // camera_info first: a publisher that waits for the image's subscriber and then sends a frame
    // (camera_info, then the image) finds both connected.
    info_filter_.subscribe(nh_, "depth/camera_info", queue_size_);
    depth_filter_.subscribe(transport_, "depth/image", queue_size_, hints);
    if (use_color_) color_filter_.subscribe(transport_, "rgb/image", queue_size_, hints);
  }

  void shutdown()
  {
    depth_filter_.unsubscribe();
    info_filter_.unsubscribe();
    color_filter_.unsubscribe();
    sync_.reset();
  }

private:
  using Policy = message_filters::sync_policies::ExactTime<sensor_msgs::Image, sensor_msgs::CameraInfo>;
  using Sync = message_filters::Synchronizer<Policy>;

  void paired(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr& info)
  {
    frame_(depth, info, use_color_ ? colorNear(depth->header.stamp) : nullptr);
  }

  // A pair the synchronizer gave up on; only those holding an image are a lost depth image.
  void dropped(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr&)
  {
    if (!depth) return;
    std::lock_guard<std::mutex> lock(info_mutex_);
    if (!any_info_)
      lost_("no camera_info", "No camera_info received yet on " + info_topic_);
    else
      lost_("unpaired", "No camera_info on " + info_topic_ + " with the depth image's stamp " +
                            std::to_string(depth->header.stamp.toSec()) + " s (the latest is stamped " +
                            std::to_string(latest_info_.toSec()) + " s)");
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
  image_transport::ImageTransport transport_;
  const int queue_size_;
  const bool use_color_;
  const double max_color_delay_;
  Frame frame_;
  Arrival arrival_;
  Lost lost_;
  const std::string depth_topic_, info_topic_;
  image_transport::SubscriberFilter depth_filter_;
  message_filters::Subscriber<sensor_msgs::CameraInfo> info_filter_;
  std::unique_ptr<Sync> sync_;
  std::mutex info_mutex_;
  ros::Time latest_info_;
  bool any_info_ = false;
  image_transport::SubscriberFilter color_filter_;
  message_filters::Cache<sensor_msgs::Image> colors_{10};
};
}  // namespace kinect_mapping
