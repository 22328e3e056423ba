#pragma once
// The odometry nodelet's input: the downsampled clouds alone (icp), or each with the features
// of its stamp (fbr, fbr_icp).
#include <functional>
#include <memory>
#include <string>

#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>

#include <kinect_mapping/Features.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/ros/shared_ptr_bridge.h>

#include "feature_message.h"

namespace kinect_mapping
{
/// The core's frame of a cloud and its features message (none when null); `error` says why a
/// message's features were left out.
inline OdometryFrame toOdometryFrame(const RosConstPtr<CloudNormal>& cloud,
                                     const kinect_mapping::FeaturesConstPtr& features, std::string* error)
{
  OdometryFrame frame;
  frame.stamp = pcl_conversions::fromPCL(cloud->header.stamp).toSec();
  frame.cloud = toPcl(cloud);
  if (features) frame.features = fromMessage(*features, error);
  return frame;
}

class OdometryInputs
{
public:
  /// A cloud, and its features (null without them).
  using Frame = std::function<void(const RosConstPtr<CloudNormal>&, const kinect_mapping::FeaturesConstPtr&)>;

  /// cloud_downsampled of `nh`, paired with features when `with_features`.
  OdometryInputs(ros::NodeHandle nh, bool with_features, Frame frame) : frame_(std::move(frame))
  {
    topics_ = nh.resolveName("cloud_downsampled");
    if (!with_features)
    {
      cloud_sub_ = nh.subscribe<CloudNormal>("cloud_downsampled", 2, [this](const RosConstPtr<CloudNormal>& cloud) {
        frame_(cloud, nullptr);
      });
      return;
    }
    topics_ += " + " + nh.resolveName("features");
    cloud_filter_.subscribe(nh, "cloud_downsampled", 2);
    features_filter_.subscribe(nh, "features", 2);
    sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(5), cloud_filter_, features_filter_);
    sync_->registerCallback(&OdometryInputs::paired, this);
  }

  /// The input topics, for /diagnostics.
  const std::string& topics() const { return topics_; }

private:
  void paired(const RosConstPtr<CloudNormal>& cloud, const kinect_mapping::FeaturesConstPtr& features)
  {
    frame_(cloud, features);
  }

  using SyncPolicy = message_filters::sync_policies::ExactTime<CloudNormal, kinect_mapping::Features>;
  Frame frame_;
  std::string topics_;
  ros::Subscriber cloud_sub_;
  message_filters::Subscriber<CloudNormal> cloud_filter_;
  message_filters::Subscriber<kinect_mapping::Features> features_filter_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
};
}  // namespace kinect_mapping
