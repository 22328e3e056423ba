#pragma once
/// The simulated Kinect's scripted hand-held paths through the room of room.h.
#include <string>

#include <kinect_mapping/sim/sensor_model.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// Camera-to-world pose (optical frame: z forward, x right, y down) at time t (s) on the scripted
/// hand-held path: a smooth closed loop around the room's center looking outwards and down,
/// periodic with scriptedPathDuration().
Isometry scriptedCameraPose(double t_seconds);
/// Period of the scripted path (s).
double scriptedPathDuration();

/// The scripted paths, every view of each constraining all six degrees of freedom.
enum class SimulatedPath
{
  /// scriptedCameraPose: a loop around the room's center, looking outwards and down.
  loop,
  /// Sweeping over the table by the south wall and the boxes on it from 0.8-1.5 m, panning.
  desk_sweep,
  /// Turning in place in the middle of the room, up to 90 deg/s, three turns per period.
  fast_rotation
};

/// Camera-to-world pose at time t (s) on `path`, periodic with simulatedPathDuration(path).
/// Under NoiseModel::kinect the hand shakes: small smooth rotations (about 0.5 deg at 2-8 Hz,
/// handHeldJitter) on top; the loop without them is scriptedCameraPose exactly.
Isometry simulatedCameraPose(SimulatedPath path, double t_seconds, NoiseModel noise_model = NoiseModel::kinect);
/// Period of `path` (s).
double simulatedPathDuration(SimulatedPath path);
/// Parses "loop", "desk_sweep" or "fast_rotation"; false (and `path` unchanged) for anything else.
bool parseSimulatedPath(const std::string& text, SimulatedPath* path);
/// "loop", "desk_sweep" or "fast_rotation".
const char* simulatedPathName(SimulatedPath path);
/// Camera-to-world pose at time t (s) in front of the bare wall of makeCalibrationWall, as one
/// calibrates a depth camera: backing away from 0.6 to 3.2 m and coming back, turning up to 15 deg,
/// the wall filling the view; periodic with calibrationWallDuration(). No shake.
Isometry calibrationWallPose(double t_seconds);
/// Period of calibrationWallPose (s).
double calibrationWallDuration();
/// The hand's shake at time t (s): a camera-frame rotation, deterministic and smooth.
Eigen::Matrix3d handHeldJitter(double t_seconds);
}  // namespace kinect_mapping
