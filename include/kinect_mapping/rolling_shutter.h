#pragma once
/// Rolling-shutter compensation. A Kinect v1's depth rows are exposed one after another over the
/// readout time, the middle row at the frame's stamp, so a moving camera measures each row from
/// its own pose and a turn shears the cloud. Each point is moved to the pose at the stamp.
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// The time (s) at which the row holding camera point `p` was exposed, relative to the stamp:
/// row fy * y / z + cy of `intrinsics.height` rows, over `readout_time`.
double rowTime(const Eigen::Vector3f& p, const CameraIntrinsics& intrinsics, double readout_time);

/// `cloud` with every point and normal moved from the camera pose of its row's exposure to the
/// one at the stamp, for a camera moving at constant velocity by `motion` (T_previous_current)
/// over `seconds`. The cloud unchanged when the readout, the time or the intrinsics are missing.
CloudNormal::Ptr compensateRollingShutter(const CloudNormal& cloud, const CameraIntrinsics& intrinsics,
                                          double readout_time, const Isometry& motion, double seconds);

/// The motion of one frame's rows: from the row exposed at the stamp's time t, the camera turns by
/// t * angular_velocity (a rotation vector) and moves by t * velocity, both per second.
struct RowMotion
{
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();

  /// The constant velocity of `motion` (T_previous_current) over `seconds`.
  static RowMotion of(const Isometry& motion, double seconds);
  RowMotion operator-(const RowMotion& other) const;
  /// T_stamp_row of the row exposed at time t.
  Isometry at(double t) const;
};

/// Moves `points` and `normals` (camera frame, each of a row exposed at `times[i]`) by `motion`.
void moveRows(const RowMotion& motion, const std::vector<double>& times, std::vector<Eigen::Vector3f>* points,
              std::vector<Eigen::Vector3f>* normals);
}  // namespace kinect_mapping
