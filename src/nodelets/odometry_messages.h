#pragma once
// The odometry nodelet's messages from the core's odometry update, and its dynamic_reconfigure answer.
#include <nav_msgs/Odometry.h>
#include <tf2_eigen/tf2_eigen.h>

#include <kinect_mapping/OdometryConfig.h>
#include <kinect_mapping/RegistrationStatus.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/twist.h>

namespace kinect_mapping
{
/// The odometry of `child_frame` in `odom_frame`; a lost frame's pose is only the last good one
/// and a twist without a tracked frame before it is unknown: both say so with a huge covariance.
inline nav_msgs::OdometryPtr toOdometryMessage(const std_msgs::Header& cloud_header, const std::string& odom_frame,
                                               const std::string& child_frame, const Isometry& T_odom_child,
                                               bool tracked, const BodyTwist& twist, bool twist_known)
{
  auto odom = boost::make_shared<nav_msgs::Odometry>();
  odom->header.stamp = cloud_header.stamp;
  odom->header.frame_id = odom_frame;
  odom->child_frame_id = child_frame;
  odom->pose.pose = tf2::toMsg(T_odom_child);
  tf2::toMsg(twist.linear, odom->twist.twist.linear);
  tf2::toMsg(twist.angular, odom->twist.twist.angular);
  const double pose_variance = tracked ? 1e-4 : 1e6;
  const double twist_variance = twist_known ? 1e-2 : 1e6;
  for (int i = 0; i < 6; ++i)
  {
    odom->pose.covariance[i * 7] = pose_variance;
    odom->twist.covariance[i * 7] = twist_variance;
  }
  return odom;
}

inline kinect_mapping::RegistrationStatusPtr toStatusMessage(const std_msgs::Header& cloud_header,
                                                             const std::string& odom_frame, RegistrationMethod method,
                                                             const OdometryUpdate& update)
{
  const RegistrationResult& r = update.registration;
  auto status = boost::make_shared<kinect_mapping::RegistrationStatus>();
  status->header.stamp = cloud_header.stamp;
  status->header.frame_id = odom_frame;
  status->method = toString(method);
  status->converged = update.tracked;
  status->degenerate = r.degenerate;
  status->keyframe = update.keyframe;
  status->reason = update.reason;
  status->fitness = r.fitness;
  status->rms = r.rms;
  status->inliers = r.inliers;
  status->iterations = r.iterations;
  status->time_ms = r.time_ms;
  status->T_target_source = tf2::eigenToTransform(r.T_target_source).transform;
  return status;
}

/// The thresholds in use, as dynamic_reconfigure's answer.
inline void toConfig(const OdometrySettings& settings, OdometryConfig* config)
{
  config->keyframe_translation = settings.keyframe_translation;
  config->keyframe_rotation_deg = settings.keyframe_rotation_deg;
  config->keyframe_min_fitness = settings.keyframe_min_fitness;
  config->max_translation = settings.max_translation;
  config->max_rotation_deg = settings.max_rotation_deg;
  config->min_fitness = settings.min_fitness;
  config->constant_velocity = settings.constant_velocity;
  config->max_lost_frames = settings.max_lost_frames;
  config->recover_with_fbr = settings.recover_with_fbr;
}
}  // namespace kinect_mapping
