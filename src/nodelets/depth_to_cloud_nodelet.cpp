// Depth image + camera_info (+ registered color) -> organized cloud, subscribing only while the
// cloud has subscribers (depth_image_proc's pattern). Each image goes with the camera_info of its
// own stamp (depth_inputs.h): the two topics come on connections of their own in no set order, so
// the latest camera_info may be another frame's. The depth range can change at run time
// (cfg/DepthToCloud.cfg). While it waits in vain for depth images, it says which image topics do exist.
#include <mutex>
#include <string>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/DepthToCloudConfig.h>
#include <kinect_mapping/ros/image_conversions.h>
#include <kinect_mapping/ros/parameters.h>
#include <kinect_mapping/ros/reconfigure.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "depth_inputs.h"
#include "image_topic_hint.h"
#include "nodelet_diagnostics.h"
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
    bool use_color = false;
    int queue_size = 5;
    pnh.param("use_color", use_color, false);
    pnh.param("max_color_delay", max_color_delay_, 0.02);
    pnh.param("queue_size", queue_size, 5);
    inputs_ = std::make_unique<DepthInputs>(
        getNodeHandle(), pnh, queue_size, use_color, max_color_delay_,
        [this](const auto& depth, const auto& info, const auto& color) { convert(depth, info, color); },
        [this] { input_.received(); }, [this](const std::string& kind, const std::string& why) { reject(kind, why); });
    input_.setTopic(inputs_->depthTopic());
    input_.watch(false);
    reconfigure_ = std::make_unique<Reconfigure<DepthToCloudConfig, DepthToCloudSettings>>(
        pnh, &settings_mutex_, &settings_, readDepthToCloudSettings,
        [](const DepthToCloudSettings& settings, DepthToCloudConfig* config) {
          config->min_depth = settings.min_depth;
          config->max_depth = settings.max_depth;
        },
        [this](const std::string& problem) { NODELET_WARN("%s", problem.c_str()); });

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&DepthToCloudNodelet::connectCallback, this);
    cloud_pub_ = getNodeHandle().advertise<Cloud>("cloud", 2, connect, connect);
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), inputs_->depthTopic());
    diagnostics_->add("depth images", [this](DiagnosticStatus& status) {
      input_.report(status);
      status.add("camera_info_topic", inputs_->infoTopic());
    });
    diagnostics_->everySecond([this] { checkSilence(); });
  }

  // Subscribed but no depth image for a while: most often a topic name that nothing publishes.
  void checkSilence()
  {
    const double silent = input_.secondsWithout(), now = ros::WallTime::now().toSec();
    if (silent < kSilenceWarning || now - last_silence_warning_ < kSilenceWarningPeriod) return;
    last_silence_warning_ = now;
    const std::string& topic = inputs_->depthTopic();
    NODELET_WARN("No depth image on %s for %.0f s; image topics published: %s (remap depth/image to the depth one: "
                 "depth_image:= of mapping.launch and replay.launch)",
                 topic.c_str(), silent, publishedImageTopics(topic).c_str());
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
    input_.watch(cloud_pub_.getNumSubscribers() > 0);
    if (cloud_pub_.getNumSubscribers() == 0)
      inputs_->shutdown();
    else if (!inputs_->subscribed())
      inputs_->subscribe();
  }

  void convert(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::CameraInfoConstPtr& info,
               const sensor_msgs::ImageConstPtr& color)
  {
    DepthToCloudSettings settings;
    {
      std::lock_guard<std::mutex> lock(settings_mutex_);
      settings = settings_;
    }
    std::string error, color_problem;
    Cloud::Ptr cloud = toCloud(*depth, *info, settings, color.get(), &error, &color_problem);
    if (inputs_->usesColor() && !color_problem.empty())
    {
      if (!color) color_problem = "no color image within " + std::to_string(max_color_delay_) + " s of the depth image";
      KM_WARN_THROTTLED(warnings_, "color", color_problem + ": cloud without color");
    }
    // Each distinct error throttled on its own: a stream repeats the same one.
    if (!cloud) return reject(error, error);
    input_.accepted();
    cloud_pub_.publish(toBoost(cloud));
  }

  double max_color_delay_ = 0.02;
  // Before the inputs, whose callbacks use them.
  RateMonitor input_{"input", "depth image"};
  ThrottledWarnings warnings_;
  std::mutex settings_mutex_;  // settings_ change between messages, in the reconfigure callback
  DepthToCloudSettings settings_;
  std::unique_ptr<Reconfigure<DepthToCloudConfig, DepthToCloudSettings>> reconfigure_;
  std::mutex connect_mutex_;
  ros::Publisher cloud_pub_;
  std::unique_ptr<DepthInputs> inputs_;

  static constexpr double kSilenceWarning = 5.0, kSilenceWarningPeriod = 10.0;
  double last_silence_warning_ = 0.0;  // only on the diagnostics' thread
  // Last, so that it stops first: its thread uses the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DepthToCloudNodelet, nodelet::Nodelet)
