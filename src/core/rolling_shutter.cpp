#include <kinect_mapping/rolling_shutter.h>

#include <algorithm>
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

RowMotion RowMotion::of(const Isometry& motion, double seconds)
{
  RowMotion result;
  if (!(seconds > 0.0)) return result;
  // Over a few milliseconds the rotation and the translation scale apart.
  const Eigen::AngleAxisd rotation(motion.linear());
  result.angular_velocity = rotation.angle() * rotation.axis() / seconds;
  result.velocity = motion.translation() / seconds;
  return result;
}

RowMotion RowMotion::operator-(const RowMotion& other) const
{
  RowMotion result;
  result.angular_velocity = angular_velocity - other.angular_velocity;
  result.velocity = velocity - other.velocity;
  return result;
}

Isometry RowMotion::at(double t) const
{
  Isometry T = Isometry::Identity();
  const Eigen::Vector3d turn = t * angular_velocity;
  if (turn.norm() > 0.0) T.linear() = Eigen::AngleAxisd(turn.norm(), turn.normalized()).toRotationMatrix();
  T.translation() = t * velocity;
  return T;
}

namespace
{
// Times on a grid this fine (s): at 90 deg/s a point 3 m away moves 0.5 micrometres in half a
// step, and a frame's 30 ms readout takes 1500 rotations instead of one per point.
constexpr double kTimeStep = 2e-5;

// The motion's rotation and translation at each step of the grid over [earliest, latest].
class RowTable
{
public:
  RowTable(const RowMotion& motion, double earliest, double latest)
    : first_step_(std::lround(earliest / kTimeStep)),
      rotations_(static_cast<size_t>(std::lround(latest / kTimeStep) - first_step_) + 1),
      translations_(rotations_.size())
  {
    for (size_t k = 0; k < rotations_.size(); ++k)
    {
      const Isometry T = motion.at((first_step_ + static_cast<long>(k)) * kTimeStep);
      rotations_[k] = T.linear().cast<float>();
      translations_[k] = T.translation().cast<float>();
    }
  }

  void move(double t, Eigen::Vector3f* point, Eigen::Vector3f* normal) const
  {
    const long last = static_cast<long>(rotations_.size()) - 1;
    const size_t k = static_cast<size_t>(std::clamp(std::lround(t / kTimeStep) - first_step_, 0L, last));
    *point = rotations_[k] * *point + translations_[k];
    if (normal) *normal = rotations_[k] * *normal;
  }

private:
  long first_step_;
  std::vector<Eigen::Matrix3f> rotations_;
  std::vector<Eigen::Vector3f> translations_;
};
}  // namespace

void moveRows(const RowMotion& motion, const std::vector<double>& times, std::vector<Eigen::Vector3f>* points,
              std::vector<Eigen::Vector3f>* normals)
{
  if (times.empty()) return;
  const auto [earliest, latest] = std::minmax_element(times.begin(), times.end());
  const RowTable table(motion, *earliest, *latest);
  for (size_t i = 0; i < points->size(); ++i) table.move(times[i], &(*points)[i], normals ? &(*normals)[i] : nullptr);
}

CloudNormal::Ptr compensateRollingShutter(const CloudNormal& cloud, const CameraIntrinsics& intrinsics,
                                          double readout_time, const Isometry& motion, double seconds)
{
  auto result = std::make_shared<CloudNormal>(cloud);
  if (!(readout_time > 0.0) || !(seconds > 0.0) || !intrinsics.valid()) return result;
  // Every row of the image lies within the readout (a point projecting outside it is clamped).
  const RowTable table(RowMotion::of(motion, seconds), -0.5 * readout_time, 0.5 * readout_time);
  for (PointNormal& p : result->points)
  {
    Eigen::Vector3f position = p.getVector3fMap(), normal = p.getNormalVector3fMap();
    if (!position.allFinite()) continue;
    table.move(rowTime(position, intrinsics, readout_time), &position, &normal);
    p.getVector3fMap() = position;
    p.getNormalVector3fMap() = normal;
  }
  return result;
}
}  // namespace kinect_mapping
