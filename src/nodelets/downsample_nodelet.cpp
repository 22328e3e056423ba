// Normals from the organized image, then range / NaN filtering and a voxel grid that averages
// positions, colors and normals. Its parameters can change at run time (cfg/Downsample.cfg).
#include <mutex>

#include <nodelet/nodelet.h>
#include <pcl_ros/point_cloud.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <kinect_mapping/DownsampleConfig.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/ros/parameters.h>
#include <kinect_mapping/ros/reconfigure.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "nodelet_diagnostics.h"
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
    reconfigure_ = std::make_unique<Reconfigure<DownsampleConfig, Settings>>(
        getPrivateNodeHandle(), &settings_mutex_, &settings_, &DownsampleNodelet::read,
        [](const Settings& settings, DownsampleConfig* config) {
          config->voxel_size = settings.downsample.voxel_size;
          config->min_range = settings.downsample.min_range;
          config->max_range = settings.downsample.max_range;
          config->min_points_per_voxel = settings.downsample.min_points_per_voxel;
          config->normal_pixel_step = settings.normals.pixel_step;
          config->normal_max_depth_change = settings.normals.max_depth_change;
        },
        [this](const std::string& problem) { NODELET_WARN("%s", problem.c_str()); });

    const std::string input_topic = getNodeHandle().resolveName("cloud");
    input_.setTopic(input_topic);
    input_.watch(false);
    {
      std::lock_guard<std::mutex> lock(connect_mutex_);
      const auto connect = boost::bind(&DownsampleNodelet::connectCallback, this);
      pub_ = getNodeHandle().advertise<CloudNormal>("cloud_downsampled", 2, connect, connect);
    }
    diagnostics_ = std::make_unique<NodeletDiagnostics>(getMTNodeHandle(), getPrivateNodeHandle(), getName(), input_topic);
    diagnostics_->add("clouds", input_);
  }

  // Reports a cloud that cannot be used, on /diagnostics and (throttled per `key`) in the log.
  void reject(const std::string& key, const std::string& reason)
  {
    input_.rejected(reason);
    KM_WARN_THROTTLED(warnings_, key, "Skipping " + reason);
  }

  void connectCallback()
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    input_.watch(pub_.getNumSubscribers() > 0);
    if (pub_.getNumSubscribers() == 0)
      sub_.shutdown();
    else if (!sub_)
      sub_ = getNodeHandle().subscribe("cloud", 2, &DownsampleNodelet::cloudCallback, this);
  }

  void cloudCallback(const RosConstPtr<Cloud>& cloud)
  {
    input_.received();
    if (cloud->height <= 1)
    {
      reject("unorganized", "an unorganized cloud: normals come from the depth image's pixel grid");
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
      reject("too few points", "a cloud of " + std::to_string(cloud->size()) + " points: " +
                                   std::to_string(out->size()) + " finite with a normal within " +
                                   std::to_string(settings.downsample.min_range) + "-" +
                                   std::to_string(settings.downsample.max_range) + " m");
      return;
    }
    input_.accepted();
    pub_.publish(toBoost(out));
  }

  RateMonitor input_{"input", "cloud"};  // before the subscriber, whose callback uses it
  std::mutex settings_mutex_;  // settings_ change between messages, in the reconfigure callback
  Settings settings_;
  std::unique_ptr<Reconfigure<DownsampleConfig, Settings>> reconfigure_;
  ThrottledWarnings warnings_;
  std::mutex connect_mutex_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
  // Last, so that it stops first: its tasks use the members above.
  std::unique_ptr<NodeletDiagnostics> diagnostics_;
};
}  // namespace kinect_mapping

PLUGINLIB_EXPORT_CLASS(kinect_mapping::DownsampleNodelet, nodelet::Nodelet)
