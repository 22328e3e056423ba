// Normals from the organized image, then range / NaN filtering and a voxel grid that averages
// positions, colors and normals.
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "ros_parameters.h"

namespace kinect_mapping
{
class DownsampleNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    const RosParameters parameters(getPrivateNodeHandle());
    for (const std::string& problem : readDownsampleSettings(parameters, &settings_)) NODELET_ERROR("%s", problem.c_str());
    for (const std::string& problem : readOrganizedNormalSettings(parameters, &normal_settings_))
      NODELET_ERROR("%s", problem.c_str());

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&DownsampleNodelet::connectCallback, this);
    pub_ = getNodeHandle().advertise<CloudNormal>("cloud_downsampled", 2, connect, connect);
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (pub_.getNumSubscribers() == 0)
      sub_.shutdown();
    else if (!sub_)
      sub_ = getNodeHandle().subscribe("cloud", 2, &DownsampleNodelet::cloudCallback, this);
  }

  void cloudCallback(const RosConstPtr<Cloud>& cloud)
  {
    if (cloud->height <= 1)
    {
      NODELET_WARN_THROTTLE(5, "Skipping an unorganized cloud: normals come from the depth image's pixel grid");
      return;
    }
    CloudNormal::Ptr out = downsampleWithNormals(*cloud, normal_settings_, settings_);
    if (out->size() < 3)
    {
      NODELET_WARN_THROTTLE(5, "Skipping a cloud of %zu points: %zu valid with a normal within %.2f-%.2f m",
                            cloud->size(), out->size(), settings_.min_range, settings_.max_range);
      return;
    }
    pub_.publish(toBoost(out));
  }

  DownsampleSettings settings_;
  OrganizedNormalSettings normal_settings_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DownsampleNodelet, nodelet::Nodelet)
