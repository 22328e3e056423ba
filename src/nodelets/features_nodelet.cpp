// Keypoints and descriptors of each downsampled cloud, computed only while someone subscribes to
// them, so ICP-only odometry never pays for features. The radii and the keypoint cap can change
// at run time (cfg/Features.cfg).
#include <atomic>
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/FeaturesConfig.h>
#include <kinect_mapping/ros/parameters.h>
#include <kinect_mapping/ros/reconfigure.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "feature_message.h"
#include "nodelet_diagnostics.h"

namespace kinect_mapping
{
class FeaturesNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    for (const std::string& problem : readFeatureSettings(RosParameters(pnh), &settings_))
      NODELET_ERROR("%s", problem.c_str());
    reconfigure_ = std::make_unique<Reconfigure<FeaturesConfig, FeatureSettings>>(
        pnh, &settings_mutex_, &settings_, readFeatureSettings,
        [](const FeatureSettings& settings, FeaturesConfig* config) {
          config->keypoint_radius = settings.keypoint_radius;
          config->descriptor_radius = settings.descriptor_radius;
          config->descriptor_spacing = settings.descriptor_spacing;
          config->normal_radius = settings.normal_radius;
          config->max_keypoints = settings.max_keypoints;
        },
        [this](const std::string& problem) { NODELET_WARN("%s", problem.c_str()); });

    const std::string input_topic = getNodeHandle().resolveName("cloud_downsampled");
    input_.setTopic(input_topic);
    input_.watch(false);
    {
      std::lock_guard<std::mutex> lock(connect_mutex_);
      const auto connect = boost::bind(&FeaturesNodelet::connectCallback, this);
      pub_ = getNodeHandle().advertise<kinect_mapping::Features>("features", 2, connect, connect);
    }
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), pnh, getName(), input_topic);
    diagnostics_->add("clouds", [this](DiagnosticStatus& status) {
      input_.report(status);
      status.add("clouds_without_keypoints", std::to_string(clouds_without_keypoints_.load()));
    });
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    input_.watch(pub_.getNumSubscribers() > 0);
    if (pub_.getNumSubscribers() == 0)
      sub_.shutdown();
    else if (!sub_)
      sub_ = getNodeHandle().subscribe("cloud_downsampled", 2, &FeaturesNodelet::cloudCallback, this);
  }

  void cloudCallback(const RosConstPtr<CloudNormal>& cloud)
  {
    input_.received();
    FeatureSettings settings;
    {
      std::lock_guard<std::mutex> lock(settings_mutex_);
      settings = settings_;
    }
    const FeatureSet features = computeFeatures(*cloud, settings);
    // Not a rejection: a featureless view (a bare wall) is the scene's, not the input's fault.
    if (features.empty())
    {
      ++clouds_without_keypoints_;
      NODELET_WARN_THROTTLE(5, "No keypoint with a descriptor in a cloud of %zu points", cloud->size());
    }
    input_.accepted();
    // An empty set is still published: the odometry pairs it with its cloud and reports the failure.
    pub_.publish(toMessage(features, cloud->header));
  }

  // Before the subscriber, whose callback uses them.
  RateMonitor input_{"input", "cloud"};
  std::atomic<size_t> clouds_without_keypoints_{0};
  std::mutex settings_mutex_;  // settings_ change between clouds, in the reconfigure callback
  FeatureSettings settings_;
  std::unique_ptr<Reconfigure<FeaturesConfig, FeatureSettings>> reconfigure_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
  // Last, so that it stops first: its tasks use the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::FeaturesNodelet, nodelet::Nodelet)
