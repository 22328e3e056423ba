#include <kinect_mapping/rolling_shutter.h>

#include <cmath>

namespace kinect_mapping
{
double rowTime(const Eigen::Vector3f& p, const CameraIntrinsics& intrinsics, double readout_time)
{
  if (!(p.z() > 0.0f) || intrinsics.height <= 0) return 0.0;
  // Rows as the sensor counts them: pixel centres at integers, the middle row at the stamp.
  const double row = intrinsics.fy * p.y() / p.z() + intrinsics.cy;
  return readout_time * ((row + 0.5) / intrinsics.height - 0.5);
}

CloudNormal::Ptr compensateRollingShutter(const CloudNormal& cloud, const CameraIntrinsics& intrinsics,
                                          double readout_time, const Isometry& motion, double seconds)
{
  auto result = std::make_shared<CloudNormal>(cloud);
  if (!(readout_time > 0.0) || !(seconds > 0.0) || !intrinsics.valid()) return result;
  // The constant-velocity pose at time t after the stamp is T_stamp * motion^(t / seconds); over a
  // few milliseconds the rotation and the translation scale apart.
  const Eigen::AngleAxisd rotation(motion.linear());
  const double angular_rate = rotation.angle() / seconds;
  const Eigen::Vector3d axis = rotation.angle() > 0.0 ? rotation.axis() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d velocity = motion.translation() / seconds;
  for (PointNormal& p : result->points)
  {
    const Eigen::Vector3f position = p.getVector3fMap();
    if (!position.allFinite()) continue;
    const double t = rowTime(position, intrinsics, readout_time);
    const Eigen::Matrix3f R = Eigen::AngleAxisd(angular_rate * t, axis).toRotationMatrix().cast<float>();
    p.getVector3fMap() = R * position + (t * velocity).cast<float>();
    p.getNormalVector3fMap() = R * p.getNormalVector3fMap();
  }
  return result;
}
}  // namespace kinect_mapping
