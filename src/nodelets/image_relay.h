#pragma once
// One topic converted into another (a compressed image into a raw one, or the other way), lazily:
// the input is subscribed only while the output has subscribers. A message that cannot be
// converted is dropped with a throttled error that says why.
#include <functional>
#include <mutex>
#include <string>

#include <nodelet/nodelet.h>
#include <ros/ros.h>

#include "compressed_images.h"

namespace kinect_mapping
{
template <typename In, typename Out>
class ImageRelay
{
public:
  using Convert = std::function<boost::shared_ptr<Out>(const In&)>;

  ImageRelay(ros::NodeHandle nh, const std::string& input, const std::string& output, Convert convert)
    : nh_(nh), input_(input), convert_(std::move(convert))
  {
    const auto connect = [this](const ros::SingleSubscriberPublisher&) { update(); };
    publisher_ = nh_.advertise<Out>(output, 5, connect, connect);
  }

  std::string input() const { return nh_.resolveName(input_); }
  std::string output() const { return publisher_.getTopic(); }

private:
  void update()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool wanted = publisher_.getNumSubscribers() > 0;
    if (wanted && !subscriber_)
      subscriber_ = nh_.subscribe<In>(input_, 5, &ImageRelay::relay, this);
    else if (!wanted && subscriber_)
      subscriber_.shutdown();
  }

  void relay(const boost::shared_ptr<const In>& message)
  {
    try
    {
      publisher_.publish(convert_(*message));
    }
    catch (const CompressedImageError& error)
    {
      ROS_ERROR_THROTTLE(5.0, "%s: image dropped: %s", input().c_str(), error.what());
    }
  }

  ros::NodeHandle nh_;
  std::string input_;
  Convert convert_;
  std::mutex mutex_;
  ros::Publisher publisher_;
  ros::Subscriber subscriber_;
};
}  // namespace kinect_mapping
