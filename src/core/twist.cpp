#include <kinect_mapping/twist.h>

#include <cmath>

#include <Eigen/Geometry>

namespace kinect_mapping
{
bool bodyTwist(const Isometry& T_odom_previous, const Isometry& T_odom_current, double dt, BodyTwist* twist)
{
  *twist = BodyTwist();
  if (!(dt > 0.0) || !std::isfinite(dt) || !T_odom_previous.matrix().allFinite() ||
      !T_odom_current.matrix().allFinite())
    return false;
  const Eigen::Matrix3d R_current = T_odom_current.linear();
  twist->linear = R_current.transpose() * (T_odom_current.translation() - T_odom_previous.translation()) / dt;
  // The rotation's axis is the same in the previous and the current body frame.
  const Eigen::AngleAxisd turn(T_odom_previous.linear().transpose() * R_current);
  twist->angular = turn.axis() * (turn.angle() / dt);
  return true;
}

bool TwistEstimator::update(double stamp, const Isometry& T_odom_body, bool tracked, BodyTwist* twist)
{
  *twist = BodyTwist();
  const bool had_previous = has_previous_;
  const double gap = stamp - previous_stamp_;
  const Isometry T_odom_previous = T_odom_previous_;
  has_previous_ = tracked;
  previous_stamp_ = stamp;
  T_odom_previous_ = T_odom_body;
  if (!tracked || !had_previous || !(gap <= max_gap_)) return false;
  return bodyTwist(T_odom_previous, T_odom_body, gap, twist);
}
}  // namespace kinect_mapping
