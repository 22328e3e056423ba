// Keypoints and descriptors of each downsampled cloud, computed only while someone subscribes to
// them, so ICP-only odometry never pays for features. The radii and the keypoint cap can change
// at run time (cfg/Features.cfg).
#include <mutex>

#include <dynamic_reconfigure/server.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/FeaturesConfig.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "feature_message.h"
#include "reconfigure.h"
#include "ros_parameters.h"

namespace kinect_mapping
{
class FeaturesNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    for (const std::string& problem : readFeatureSettings(RosParameters(pnh), &settings_))
      NODELET_ERROR("%s", problem.c_str());
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<FeaturesConfig>>(pnh);
    reconfigure_->setCallback([this](FeaturesConfig& config, uint32_t) {
      std::lock_guard<std::mutex> lock(settings_mutex_);
      // The server's first call brings the parameters the start read (and reported) already; every
      // call answers with the values in use, which the server writes to the parameter server.
      if (!first_reconfigure_)
      {
        FeatureSettings candidate = settings_;
        for (const std::string& problem : readFeatureSettings(requestParameters(config), &candidate))
          NODELET_WARN("dynamic_reconfigure rejected: %s", problem.c_str());
        settings_ = candidate;
      }
      first_reconfigure_ = false;
      config.keypoint_radius = settings_.keypoint_radius;
      config.descriptor_radius = settings_.descriptor_radius;
      config.descriptor_spacing = settings_.descriptor_spacing;
      config.normal_radius = settings_.normal_radius;
      config.max_keypoints = settings_.max_keypoints;
    });

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&FeaturesNodelet::connectCallback, this);
    pub_ = getNodeHandle().advertise<kinect_mapping::Features>("features", 2, connect, connect);
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (pub_.getNumSubscribers() == 0)
      sub_.shutdown();
    else if (!sub_)
      sub_ = getNodeHandle().subscribe("cloud_downsampled", 2, &FeaturesNodelet::cloudCallback, this);
  }

  void cloudCallback(const RosConstPtr<CloudNormal>& cloud)
  {
    FeatureSettings settings;
    {
      std::lock_guard<std::mutex> lock(settings_mutex_);
      settings = settings_;
    }
    const FeatureSet features = computeFeatures(*cloud, settings);
    if (features.empty())
      NODELET_WARN_THROTTLE(5, "No keypoint with a descriptor in a cloud of %zu points", cloud->size());
    // An empty set is still published: registration pairs it with its cloud and reports the failure.
    pub_.publish(toMessage(features, cloud->header));
  }

  std::mutex settings_mutex_;  // settings_ change between clouds, in the reconfigure callback
  FeatureSettings settings_;
  bool first_reconfigure_ = true;
  std::unique_ptr<dynamic_reconfigure::Server<FeaturesConfig>> reconfigure_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::FeaturesNodelet, nodelet::Nodelet)
