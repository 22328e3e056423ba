// Normals from the organized image, then range / NaN filtering and a voxel grid that averages
// positions, colors and normals. Its parameters can change at run time (cfg/Downsample.cfg).
#include <mutex>

#include <dynamic_reconfigure/server.h>
#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/DownsampleConfig.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/shared_ptr_bridge.h>

#include "reconfigure.h"
#include "ros_parameters.h"
#include "throttled_warnings.h"

namespace kinect_mapping
{
class DownsampleNodelet : public nodelet::Nodelet
{
  struct Settings
  {
    DownsampleSettings downsample;
    OrganizedNormalSettings normals;
  };

  static std::vector<std::string> read(const ParameterSource& source, Settings* settings)
  {
    std::vector<std::string> problems = readDownsampleSettings(source, &settings->downsample);
    for (const std::string& problem : readOrganizedNormalSettings(source, &settings->normals))
      problems.push_back(problem);
    return problems;
  }

  void onInit() override
  {
    for (const std::string& problem : read(RosParameters(getPrivateNodeHandle()), &settings_))
      NODELET_ERROR("%s", problem.c_str());
    // The start's problems are reported above; the server's first call puts the values used back
    // on the parameter server.
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<DownsampleConfig>>(getPrivateNodeHandle());
    reconfigure_->setCallback([this](DownsampleConfig& config, uint32_t) {
      std::lock_guard<std::mutex> lock(settings_mutex_);
      for (const std::string& problem : applyReconfigure(&config, applied_, &settings_, read))
        if (!first_reconfigure_) NODELET_WARN("dynamic_reconfigure rejected: %s", problem.c_str());
      first_reconfigure_ = false;
      applied_ = config;
    });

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
      KM_WARN_THROTTLED(warnings_, "unorganized",
                        "Skipping an unorganized cloud: normals come from the depth image's pixel grid");
      return;
    }
    Settings settings;
    {
      std::lock_guard<std::mutex> lock(settings_mutex_);
      settings = settings_;
    }
    CloudNormal::Ptr out = downsampleWithNormals(*cloud, settings.normals, settings.downsample);
    if (out->size() < 3)
    {
      KM_WARN_THROTTLED(warnings_, "too few points",
                        "Skipping a cloud of " + std::to_string(cloud->size()) + " points: " +
                            std::to_string(out->size()) + " finite with a normal within " +
                            std::to_string(settings.downsample.min_range) + "-" +
                            std::to_string(settings.downsample.max_range) + " m");
      return;
    }
    pub_.publish(toBoost(out));
  }

  std::mutex settings_mutex_;  // settings_ change between messages, in the reconfigure callback
  Settings settings_;
  DownsampleConfig applied_ = DownsampleConfig::__getDefault__();
  bool first_reconfigure_ = true;
  std::unique_ptr<dynamic_reconfigure::Server<DownsampleConfig>> reconfigure_;
  ThrottledWarnings warnings_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DownsampleNodelet, nodelet::Nodelet)
