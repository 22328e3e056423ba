#pragma once
/// The velocity of a tracked body from its consecutive poses, as nav_msgs/Odometry reports it.
#include <Eigen/Core>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// Linear (m/s) and angular (rad/s) velocity in the body's own frame at the later pose.
struct BodyTwist
{
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();
};

/// The constant twist that moves the body from `T_odom_previous` to `T_odom_current` in `dt` s,
/// in the current body frame (nav_msgs/Odometry's twist is in child_frame_id's axes). False, and
/// a zero twist, when `dt` is not positive and finite or a pose is not finite.
bool bodyTwist(const Isometry& T_odom_previous, const Isometry& T_odom_current, double dt, BodyTwist* twist);

/// Twists of an odometry stream: each tracked frame's from the previous frame, when that one was
/// tracked too and not too long before.
class TwistEstimator
{
public:
  /// Frames further apart than `max_gap` (s) give no twist: the motion between is unknown.
  explicit TwistEstimator(double max_gap = 1.0) : max_gap_(max_gap) {}

  /// The twist at this frame; false (and a zero twist) when this or the previous frame was not
  /// tracked, there is no previous frame, or the gap is not in (0, max_gap].
  bool update(double stamp, const Isometry& T_odom_body, bool tracked, BodyTwist* twist);
  /// Forgets the previous frame (the odometry restarted).
  void reset() { has_previous_ = false; }

private:
  double max_gap_;
  bool has_previous_ = false;
  double previous_stamp_ = 0.0;
  Isometry T_odom_previous_ = Isometry::Identity();
};
}  // namespace kinect_mapping
