#include <kinect_mapping/sim/path.h>

#include <cmath>

namespace kinect_mapping
{
namespace
{
constexpr double kDegToRad = M_PI / 180.0;

constexpr double kPathDuration = 30.0;
constexpr double kDeskSweepDuration = 24.0;
constexpr double kFastRotationDuration = 24.0;
constexpr double kCalibrationWallDuration = 40.0;

// Camera-to-world pose at `position` looking along `forward` (not vertical), rolled by `roll`
// about the optical axis.
Isometry lookAlong(const Eigen::Vector3d& position, const Eigen::Vector3d& forward, double roll)
{
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d rotation;
  rotation << x, y, z;
  Isometry pose = Isometry::Identity();
  pose.linear() = rotation * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

// Over the table by the south wall (top at z = 0.72, centered at x = 0.6, y = -2.05): the
// camera sways along the table, its optical axis meeting the table, its boxes or the wall
// 0.8-1.4 m away, panning over the boxes, the wall shelf and the folding screen beside it.
// (Further away or further right, views of the table top and the wall alone constrain sliding
// along the wall less: viewConditioning fell to 0.024.)
Isometry deskSweepPose(double t)
{
  const double phase = 2.0 * M_PI * t / kDeskSweepDuration;
  const Eigen::Vector3d position(0.4 + 0.6 * std::sin(phase), -1.2 + 0.12 * std::sin(2.0 * phase + 0.7),
                                 1.4 + 0.12 * std::sin(3.0 * phase + 0.3));
  const Eigen::Vector3d target(0.4 + 0.45 * std::sin(phase - 0.5), -2.1, 0.7 + 0.1 * std::sin(2.0 * phase));
  return lookAlong(position, target - position, 4.0 * std::sin(3.0 * phase) * kDegToRad);
}

// Turning in place: yaw rate 90 * (1 - cos) / 2 deg/s over 12 s, so 540 deg per 12 s and three
// whole turns per period; pitched down to keep the floor in view.
Isometry fastRotationPose(double t)
{
  const double half = 0.5 * kFastRotationDuration;
  const double peak_rate = 90.0 * kDegToRad;
  const double yaw = 0.5 * peak_rate * (t - half / (2.0 * M_PI) * std::sin(2.0 * M_PI * t / half));
  const double phase = 2.0 * M_PI * t / kFastRotationDuration;
  const double pitch = (-24.0 + 4.0 * std::sin(4.0 * phase)) * kDegToRad;
  const Eigen::Vector3d position(0.2 + 0.1 * std::sin(phase), 0.1 * std::cos(phase), 1.35);
  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  return lookAlong(position, forward, 2.0 * std::sin(3.0 * phase) * kDegToRad);
}
}  // namespace

Eigen::Matrix3d handHeldJitter(double t)
{
  // Per axis three incommensurate sines of 2-8 Hz: about 0.5 deg RMS, peaks near 1 deg.
  static const double kFrequency[3][3] = {{2.3, 4.7, 7.9}, {2.9, 5.3, 7.1}, {2.1, 3.7, 6.1}};
  static const double kAmplitudeDeg[3][3] = {{0.45, 0.2, 0.08}, {0.4, 0.18, 0.08}, {0.25, 0.12, 0.05}};
  static const double kPhase[3][3] = {{0.3, 1.9, 4.1}, {2.2, 0.6, 3.3}, {5.1, 2.8, 1.2}};
  double angle[3];
  for (int axis = 0; axis < 3; ++axis)
  {
    angle[axis] = 0.0;
    for (int k = 0; k < 3; ++k)
      angle[axis] += kAmplitudeDeg[axis][k] * kDegToRad * std::sin(2.0 * M_PI * kFrequency[axis][k] * t + kPhase[axis][k]);
  }
  return (Eigen::AngleAxisd(angle[0], Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(angle[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(angle[2], Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

Isometry simulatedCameraPose(SimulatedPath path, double t_seconds, NoiseModel noise_model)
{
  Isometry pose = Isometry::Identity();
  switch (path)
  {
    case SimulatedPath::loop:
      pose = scriptedCameraPose(t_seconds);
      break;
    case SimulatedPath::desk_sweep:
      pose = deskSweepPose(t_seconds);
      break;
    case SimulatedPath::fast_rotation:
      pose = fastRotationPose(t_seconds);
      break;
  }
  if (noise_model == NoiseModel::kinect)
    pose.linear() = pose.linear() * handHeldJitter(t_seconds);
  return pose;
}

double simulatedPathDuration(SimulatedPath path)
{
  switch (path)
  {
    case SimulatedPath::loop:
      return kPathDuration;
    case SimulatedPath::desk_sweep:
      return kDeskSweepDuration;
    case SimulatedPath::fast_rotation:
      return kFastRotationDuration;
  }
  return kPathDuration;
}

bool parseSimulatedPath(const std::string& text, SimulatedPath* path)
{
  for (const SimulatedPath candidate : {SimulatedPath::loop, SimulatedPath::desk_sweep, SimulatedPath::fast_rotation})
    if (text == simulatedPathName(candidate))
    {
      *path = candidate;
      return true;
    }
  return false;
}

const char* simulatedPathName(SimulatedPath path)
{
  switch (path)
  {
    case SimulatedPath::loop:
      return "loop";
    case SimulatedPath::desk_sweep:
      return "desk_sweep";
    case SimulatedPath::fast_rotation:
      return "fast_rotation";
  }
  return "unknown";
}

double calibrationWallDuration() { return kCalibrationWallDuration; }

Isometry calibrationWallPose(double t_seconds)
{
  // The wall is the plane x = 0, seen from +x; distance, yaw and pitch on incommensurate periods,
  // so every part of the image sees the wall from near and far.
  const double phase = 2.0 * M_PI * t_seconds / kCalibrationWallDuration;
  const double distance = 1.9 - 1.3 * std::cos(phase);
  const double yaw = 15.0 * kDegToRad * std::sin(3.0 * phase + 0.4);
  const double pitch = 12.0 * kDegToRad * std::sin(5.0 * phase + 1.1);
  const Eigen::Vector3d position(distance, 0.3 * std::sin(2.0 * phase), 1.5 + 0.2 * std::sin(7.0 * phase));
  const Eigen::Vector3d forward(-std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  return lookAlong(position, forward, 5.0 * kDegToRad * std::sin(4.0 * phase));
}

double scriptedPathDuration() { return kPathDuration; }

Isometry scriptedCameraPose(double t_seconds)
{
  const double theta = 2.0 * M_PI * t_seconds / kPathDuration;
  const double radius_x = 1.2 + 0.15 * std::sin(3.0 * theta);
  const double radius_y = 0.85 + 0.1 * std::sin(2.0 * theta + 1.0);
  const Eigen::Vector3d position(radius_x * std::cos(theta), radius_y * std::sin(theta),
                                 1.35 + 0.08 * std::sin(2.0 * theta));
  // Looking roughly outwards, swaying in yaw and pitch like a hand-held sensor. Pitched down
  // enough that the floor fills the lower part of every view: a wall seen alone (with the
  // camera's height unconstrained) is what makes ICP slide.
  const double yaw = theta + 0.25 * std::sin(2.0 * theta) + 0.15 * std::sin(5.0 * theta);
  const double pitch = (-22.0 + 5.0 * std::sin(3.0 * theta + 0.5)) * kDegToRad;
  const double roll = 3.0 * std::sin(5.0 * theta) * kDegToRad;

  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d rotation;
  rotation << right, down, forward;
  Isometry pose = Isometry::Identity();
  pose.linear() = rotation * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}
}  // namespace kinect_mapping
