// Range / NaN filtering and a voxel grid on each organized cloud.
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "ros_parameters.h"

namespace kinect_mapping
{
class DownsampleNodelet : public nodelet::Nodelet
{
  void onInit() override
  {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    for (const std::string& problem : readDownsampleSettings(RosParameters(pnh), &settings_))
      NODELET_ERROR("%s", problem.c_str());

    std::lock_guard<std::mutex> lock(connect_mutex_);
    const auto connect = boost::bind(&DownsampleNodelet::connectCallback, this);
    pub_ = getNodeHandle().advertise<Cloud>("cloud_downsampled", 2, connect, connect);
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
    Cloud::Ptr out = downsample(*cloud, settings_);
    if (out->empty())
    {
      NODELET_WARN_THROTTLE(5, "Skipping a cloud of %zu points: none valid within %.2f-%.2f m", cloud->size(),
                            settings_.min_range, settings_.max_range);
      return;
    }
    pub_.publish(toBoost(out));
  }

  DownsampleSettings settings_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DownsampleNodelet, nodelet::Nodelet)
