#pragma once
/// Rolling-shutter compensation. A Kinect v1's depth rows are exposed one after another over the
/// readout time, the middle row at the frame's stamp, so a moving camera measures each row from
/// its own pose and a turn shears the cloud. Each point is moved to the pose at the stamp.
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
}  // namespace kinect_mapping
