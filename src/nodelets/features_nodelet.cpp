// Keypoints and descriptors of each downsampled cloud, computed only while someone subscribes to
// them, so ICP-only odometry never pays for features.
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/shared_ptr_bridge.h>

#include "feature_message.h"
#include "ros_parameters.h"

namespace kinect_mapping
{
class FeaturesNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    for (const std::string& problem : readFeatureSettings(RosParameters(getPrivateNodeHandle()), &settings_))
      NODELET_ERROR("%s", problem.c_str());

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
    const FeatureSet features = computeFeatures(*cloud, settings_);
    if (features.empty())
      NODELET_WARN_THROTTLE(5, "No keypoint with a descriptor in a cloud of %zu points", cloud->size());
    // An empty set is still published: registration pairs it with its cloud and reports the failure.
    pub_.publish(toMessage(features, cloud->header));
  }

  FeatureSettings settings_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::FeaturesNodelet, nodelet::Nodelet)
