// Depth image + camera_info (+ registered color) -> organized cloud, subscribing only while the
// cloud has subscribers (depth_image_proc's pattern). Each image is paired with the camera_info of
// its own stamp, as image_transport's CameraSubscriber does: the two topics come on connections of
// their own in no set order, so the latest camera_info may be another frame's (of another size, or
// other intrinsics). The depth range can change at run time (cfg/DepthToCloud.cfg). While it
// waits in vain for depth images, it says which image topics do exist.
#include <algorithm>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include <dynamic_reconfigure/server.h>
#include <nodelet/nodelet.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <kinect_mapping/DepthToCloudConfig.h>
#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/ros/image_conversions.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "nodelet_diagnostics.h"
#include "reconfigure.h"
#include "ros_parameters.h"
#include "throttled_warnings.h"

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
    depth_topic_ = getNodeHandle().resolveName("depth/image");
    info_topic_ = getNodeHandle().resolveName("depth/camera_info");
    input_.setTopic(depth_topic_);
    input_.watch(false);
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<DepthToCloudConfig>>(pnh);
    reconfigure_->setCallback([this](DepthToCloudConfig& config, uint32_t) {
      std::lock_guard<std::mutex> lock(data_mutex_);
      // The server's first call brings the parameters the start read (and reported) already; every
      // call answers with the values in use, which the server writes to the parameter server.
      if (!first_reconfigure_)
      {
        DepthToCloudSettings candidate = settings_;
        for (const std::string& problem : readDepthToCloudSettings(requestParameters(config), &candidate))
          NODELET_WARN("dynamic_reconfigure rejected: %s", problem.c_str());
        settings_ = candidate;
      }
      first_reconfigure_ = false;
      config.min_depth = settings_.min_depth;
      config.max_depth = settings_.max_depth;
    });

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&DepthToCloudNodelet::connectCallback, this);
    cloud_pub_ = getNodeHandle().advertise<Cloud>("cloud", 2, connect, connect);

    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), depth_topic_);
    diagnostics_->add("depth images", [this](DiagnosticStatus& status) {
      input_.report(status);
      status.add("camera_info_topic", info_topic_);
    });
    diagnostics_->everySecond([this] { checkSilence(); });
  }

  // Subscribed but no depth image for a while: most often a topic name that nothing publishes.
  void checkSilence()
  {
    const double silent = input_.secondsWithout();
    const double now = ros::WallTime::now().toSec();
    if (silent < kSilenceWarning || now - last_silence_warning_ < kSilenceWarningPeriod) return;
    last_silence_warning_ = now;
    std::string images;
    ros::master::V_TopicInfo topics;
    if (ros::master::getTopics(topics))
      for (const ros::master::TopicInfo& topic : topics)
        if (topic.datatype == "sensor_msgs/Image" && topic.name != depth_topic_)
          images += (images.empty() ? "" : ", ") + topic.name;
    NODELET_WARN("No depth image on %s for %.0f s; image topics published: %s (remap depth/image to the depth one: "
                 "depth_image:= of mapping.launch and replay.launch)",
                 depth_topic_.c_str(), silent, images.empty() ? "none" : images.c_str());
  }

  // Reports a message that cannot be used, on /diagnostics and (throttled per `key`) in the log.
  void reject(const std::string& key, const std::string& reason)
  {
    input_.rejected(reason);
    KM_WARN_THROTTLED(warnings_, key, reason + ": skipping the depth image");
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    ros::NodeHandle& nh = getNodeHandle();
    input_.watch(cloud_pub_.getNumSubscribers() > 0);
    if (cloud_pub_.getNumSubscribers() == 0)
    {
      depth_sub_.shutdown();
      info_sub_.shutdown();
      color_sub_.shutdown();
      std::lock_guard<std::mutex> data_lock(data_mutex_);
      waiting_.clear();
    }
    else if (!depth_sub_)
    {
      // camera_info is small: a queue as long as the kept ones, so that a burst of frames loses
      // images (the depth queue) rather than the camera_info of the images that get through.
      info_sub_ = nh.subscribe("depth/camera_info", kKeptInfos, &DepthToCloudNodelet::infoCallback, this);
      depth_sub_ = nh.subscribe("depth/image", queue_size_, &DepthToCloudNodelet::depthCallback, this);
      if (use_color_) color_sub_ = nh.subscribe("rgb/image", queue_size_, &DepthToCloudNodelet::colorCallback, this);
    }
  }

  void infoCallback(const sensor_msgs::CameraInfoConstPtr& info)
  {
    std::vector<sensor_msgs::ImageConstPtr> ready, expired;
    {
      std::lock_guard<std::mutex> lock(data_mutex_);
      infos_.push_back(info);
      while (infos_.size() > kKeptInfos) infos_.pop_front();
      // camera_info comes in the order of its stamps: once a later one is here, an image's own
      // is lost. Earlier ones come while the camera_info stream lags behind the images (a burst).
      for (auto it = waiting_.begin(); it != waiting_.end();)
      {
        if ((*it)->header.stamp == info->header.stamp)
          ready.push_back(*it);
        else if ((*it)->header.stamp < info->header.stamp)
          expired.push_back(*it);
        else
        {
          ++it;
          continue;
        }
        it = waiting_.erase(it);
      }
    }
    for (const auto& image : expired) warnUnpaired(image);
    for (const auto& image : ready) convert(image, info);
  }

  // The camera_info of the image's stamp (the latest of them), or null; under data_mutex_.
  sensor_msgs::CameraInfoConstPtr infoAt(const ros::Time& stamp) const
  {
    for (auto it = infos_.rbegin(); it != infos_.rend(); ++it)
      if ((*it)->header.stamp == stamp) return *it;
    return nullptr;
  }

  void warnUnpaired(const sensor_msgs::ImageConstPtr& depth)
  {
    sensor_msgs::CameraInfoConstPtr latest;
    {
      std::lock_guard<std::mutex> lock(data_mutex_);
      if (!infos_.empty()) latest = infos_.back();
    }
    if (!latest)
      reject("no camera_info", "No camera_info received yet on " + info_topic_);
    else
      reject("unpaired", "No camera_info on " + info_topic_ + " with the depth image's stamp " +
                             std::to_string(depth->header.stamp.toSec()) + " s (the latest is stamped " +
                             std::to_string(latest->header.stamp.toSec()) + " s)");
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

  // An image waits for its camera_info until a later one has come, or until queue_size images
  // wait (the oldest goes).
  void depthCallback(const sensor_msgs::ImageConstPtr& depth)
  {
    input_.received();
    sensor_msgs::CameraInfoConstPtr info;
    sensor_msgs::ImageConstPtr expired;
    {
      std::lock_guard<std::mutex> lock(data_mutex_);
      info = infoAt(depth->header.stamp);
      if (!info)
      {
        waiting_.push_back(depth);
        if (waiting_.size() > static_cast<size_t>(std::max(queue_size_, 1)))
        {
          expired = waiting_.front();
          waiting_.pop_front();
        }
      }
    }
    if (expired) warnUnpaired(expired);
    if (info) convert(depth, info);
  }

  void convert(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr& info)
  {
    sensor_msgs::ImageConstPtr color;
    DepthToCloudSettings settings;
    {
      std::lock_guard<std::mutex> lock(data_mutex_);
      settings = settings_;
      if (use_color_) color = colorNear(depth->header.stamp);
    }
    DepthImageView view;
    ImageStorage depth_pixels, color_pixels;
    const std::string depth_problem = toDepthImageView(*depth, &view, &depth_pixels);
    if (!depth_problem.empty())
    {
      reject(depth_problem, depth_problem);
      return;
    }
    ColorImageView color_view;
    const std::string color_problem = color ? toColorImageView(*color, &color_view, &color_pixels)
                                      : "no color image within " + std::to_string(max_color_delay_) + " s of the depth image";
    const bool color_ok = color_problem.empty();
    if (use_color_ && !color_ok) KM_WARN_THROTTLED(warnings_, "color", color_problem + ": cloud without color");

    std::string error;
    Cloud::Ptr cloud = depthToCloud(view, toIntrinsics(*info), settings, color_ok ? &color_view : nullptr, &error);
    if (!cloud)
    {
      // Each distinct error throttled on its own: a stream repeats the same one.
      reject(error, error);
      return;
    }
    input_.accepted();
    pcl_conversions::toPCL(depth->header, cloud->header);
    // tf2 rejects frame ids with a leading slash, which the 2011 TUM RGB-D bags still use.
    if (!cloud->header.frame_id.empty() && cloud->header.frame_id[0] == '/') cloud->header.frame_id.erase(0, 1);
    cloud_pub_.publish(toBoost(cloud));
  }

  bool use_color_ = false;
  double max_color_delay_ = 0.02;
  int queue_size_ = 5;
  std::string depth_topic_, info_topic_;
  // Before the subscribers, whose callbacks use it.
  RateMonitor input_{"input", "depth image"};

  std::mutex connect_mutex_;
  ros::Publisher cloud_pub_;
  ros::Subscriber depth_sub_, info_sub_, color_sub_;

  std::unique_ptr<dynamic_reconfigure::Server<DepthToCloudConfig>> reconfigure_;
  ThrottledWarnings warnings_;

  std::mutex data_mutex_;  // also orders settings_ changes (reconfigure) between messages
  DepthToCloudSettings settings_;
  bool first_reconfigure_ = true;
  // Enough camera_info for the images still in the depth queue (a burst) to find theirs.
  static constexpr size_t kKeptInfos = 30;
  std::deque<sensor_msgs::CameraInfoConstPtr> infos_;
  std::deque<sensor_msgs::ImageConstPtr> waiting_;  // images whose camera_info has not come yet
  std::deque<sensor_msgs::ImageConstPtr> colors_;

  static constexpr double kSilenceWarning = 5.0, kSilenceWarningPeriod = 10.0;
  double last_silence_warning_ = 0.0;  // only on the diagnostics' thread
  // Last, so that it stops first: its thread uses the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DepthToCloudNodelet, nodelet::Nodelet)
