#pragma once
// What image_transport's CameraSubscriber does not tell: which depth images its synchronizer
// (message_filters' ExactTime) dropped for want of the camera_info of their stamp. It drops an
// image once a pair of a later stamp has gone out, or once more than its queue's length wait.
// Told of every image and camera_info as they arrive (subscriptions beside the CameraSubscriber's,
// on the same connections) and of the pairs it delivers, this names the images it lost, and why.
#include <algorithm>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include <ros/time.h>

namespace kinect_mapping
{
class UnpairedImages
{
public:
  explicit UnpairedImages(size_t queue_size) : queue_size_(std::max<size_t>(queue_size, 1)) {}

  void infoArrived(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_info_ = stamp;
    any_info_ = true;
  }

  /// The stamp of the oldest image waiting when now too many wait: lost.
  std::vector<ros::Time> imageArrived(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // Already paired: its arrival is seen after the pair went out (the callbacks' order is not ours).
    if (std::find(recent_pairs_.begin(), recent_pairs_.end(), stamp) != recent_pairs_.end()) return {};
    waiting_.push_back(stamp);
    std::vector<ros::Time> lost;
    while (waiting_.size() > queue_size_)
    {
      lost.push_back(waiting_.front());
      waiting_.pop_front();
    }
    return lost;
  }

  /// The stamps of the images lost now that the pair at `stamp` went out: those waiting before it.
  /// (An older image arriving later is still paired when its camera_info comes after it: a bag
  /// looping back in time.)
  std::vector<ros::Time> paired(const ros::Time& stamp)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    recent_pairs_.push_back(stamp);
    if (recent_pairs_.size() > queue_size_) recent_pairs_.pop_front();
    std::vector<ros::Time> lost;
    for (const ros::Time& waiting : waiting_)
      if (waiting < stamp) lost.push_back(waiting);
    waiting_.erase(std::remove_if(waiting_.begin(), waiting_.end(), [&](const ros::Time& t) { return t <= stamp; }),
                   waiting_.end());
    return lost;
  }

  /// Forgets the images waiting (the subscriptions end).
  void clear()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    waiting_.clear();
  }

  /// Why the image at `stamp` found no camera_info on `info_topic`, and its kind (to throttle by).
  std::string reason(const ros::Time& stamp, const std::string& info_topic, std::string* kind) const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    *kind = any_info_ ? "unpaired" : "no camera_info";
    if (!any_info_) return "No camera_info received yet on " + info_topic;
    return "No camera_info on " + info_topic + " with the depth image's stamp " + std::to_string(stamp.toSec()) +
           " s (the latest is stamped " + std::to_string(latest_info_.toSec()) + " s)";
  }

private:
  const size_t queue_size_;
  mutable std::mutex mutex_;
  std::deque<ros::Time> waiting_, recent_pairs_;
  ros::Time latest_info_;
  bool any_info_ = false;
};
}  // namespace kinect_mapping
