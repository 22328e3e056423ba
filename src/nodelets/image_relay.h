#pragma once
// One topic converted into another (a compressed image into a raw one, or the other way), lazily:
// the input is subscribed only while the output has subscribers. A message that cannot be
// converted is dropped with a throttled error that says why. Its input rate goes to /diagnostics
// through monitor(); the silence timeout runs only once a first message came, since a decoder in a
// chain that replays a raw bag is rightly never fed.
#include <functional>
#include <mutex>
#include <string>

#include <nodelet/nodelet.h>
#include <ros/ros.h>

#include <kinect_mapping/ros/compressed_images.h>
#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
template <typename In, typename Out>
class ImageRelay
{
public:
  using Convert = std::function<boost::shared_ptr<Out>(const In&)>;

  /// `what` names one input message in the diagnostics' text ("compressed depth image").
  ImageRelay(const ros::NodeHandle& nh, const std::string& input, const std::string& output, Convert convert,
             const std::string& what)
    : nh_(nh), input_(input), convert_(std::move(convert)), monitor_("input", what)
  {
    monitor_.setTopic(nh_.resolveName(input_));
    const auto connect = [this](const ros::SingleSubscriberPublisher&) { update(); };
    // The connect callback runs on a queue thread and may come before advertise() returns (a
    // subscriber already waiting): it finds no publisher then, and the update below catches up.
    ros::Publisher publisher = nh_.advertise<Out>(output, 5, connect, connect);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      publisher_ = publisher;
    }
    update();
  }

  std::string input() const { return nh_.resolveName(input_); }
  std::string output() const { return publisher_.getTopic(); }
  const RateMonitor& monitor() const { return monitor_; }

private:
  void update()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!publisher_) return;
    const bool wanted = publisher_.getNumSubscribers() > 0;
    if (wanted && !subscriber_)
      subscriber_ = nh_.subscribe<In>(input_, 5, &ImageRelay::relay, this);
    else if (!wanted && subscriber_)
      subscriber_.shutdown();
    monitor_.watch(wanted && fed_);
  }

  void relay(const boost::shared_ptr<const In>& message)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!fed_) monitor_.watch(true);
      fed_ = true;
    }
    monitor_.received();
    try
    {
      publisher_.publish(convert_(*message));
      monitor_.accepted();
    }
    catch (const CompressedImageError& error)
    {
      monitor_.rejected(error.what());
      ROS_ERROR_THROTTLE(5.0, "%s: image dropped: %s", input().c_str(), error.what());
    }
  }

  ros::NodeHandle nh_;
  std::string input_;
  Convert convert_;
  std::mutex mutex_;
  bool fed_ = false;          // a first input came: from then on its silence is a fault
  RateMonitor monitor_;       // before the publisher, whose connect callback uses it
  ros::Publisher publisher_;
  ros::Subscriber subscriber_;
};
}  // namespace kinect_mapping
