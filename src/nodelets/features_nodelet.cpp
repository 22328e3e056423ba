// Normals for every downsampled cloud; keypoints and descriptors only while someone subscribes to
// them, so ICP-only odometry never pays for features.
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/normals.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "feature_message.h"
#include "ros_parameters.h"

namespace kinect_mapping
{
class FeaturesNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    const RosParameters parameters(pnh);
    for (const std::string& problem : readNormalSettings(parameters, &normal_settings_))
      NODELET_ERROR("%s", problem.c_str());
    for (const std::string& problem : readFeatureSettings(parameters, &feature_settings_))
      NODELET_ERROR("%s", problem.c_str());

    std::lock_guard<std::mutex> lock(connect_mutex_);
    ros::NodeHandle& nh = getNodeHandle();
    const auto connect = boost::bind(&FeaturesNodelet::connectCallback, this);
    normals_pub_ = nh.advertise<CloudNormal>("cloud_normals", 2, connect, connect);
    features_pub_ = nh.advertise<kinect_mapping::Features>("features", 2, connect, connect);
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (normals_pub_.getNumSubscribers() == 0 && features_pub_.getNumSubscribers() == 0)
      sub_.shutdown();
    else if (!sub_)
      sub_ = getNodeHandle().subscribe("cloud_downsampled", 2, &FeaturesNodelet::cloudCallback, this);
  }

  void cloudCallback(const RosConstPtr<Cloud>& cloud)
  {
    CloudNormal::Ptr with_normals = computeNormals(*cloud, normal_settings_);
    if (with_normals->size() < 3)
    {
      NODELET_WARN_THROTTLE(5, "Skipping a cloud of %zu points: only %zu have a normal", cloud->size(),
                            with_normals->size());
      return;
    }
    if (features_pub_.getNumSubscribers() > 0)
    {
      const FeatureSet features = computeFeatures(*with_normals, feature_settings_);
      if (features.empty())
        NODELET_WARN_THROTTLE(5, "No keypoint with a descriptor in a cloud of %zu points", with_normals->size());
      features_pub_.publish(toMessage(features, cloud->header));
    }
    normals_pub_.publish(toBoost(with_normals));
  }

  NormalSettings normal_settings_;
  FeatureSettings feature_settings_;
  std::mutex connect_mutex_;
  ros::Publisher normals_pub_, features_pub_;
  ros::Subscriber sub_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::FeaturesNodelet, nodelet::Nodelet)
