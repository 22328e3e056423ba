#pragma once
// The simulated inputs: the simulator's paths and noise models, rendered in-process into the mapping
// pipeline with every method and loop closure on and off, against the path's exact poses.
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <kinect_mapping/local_model.h>
#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/verified_registration.h>

#include "table.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
/// The methods the rows compare: icp and fbr_icp.
std::vector<RegistrationMethod> benchmarkedMethods();

/// The simulator's paths and noise models by name, all of them, in the table's order.
std::vector<std::string> simulatedPathNames();
std::vector<std::string> noiseModelNames();
/// What runs without --noise-models: the camera's default (kinect) alone, which keeps the default run
/// within about five minutes; ideal and basic when asked for.
std::vector<std::string> defaultNoiseModels();
/// What --quick runs: the camera's default.
std::string quickNoiseModel();

/// Camera-to-world pose (optical frame) of a named path at time t (s), as the camera of a noise
/// model moves along it (the kinect model's hand shakes), and its duration (s).
struct PathChoice
{
  std::string name;
  std::function<Isometry(double)> pose;
  double duration = 0.0;
};
/// Throws std::invalid_argument for a name simulatedPathNames() or noiseModelNames() does not list.
PathChoice simulatedPath(const std::string& name, const std::string& noise_model);
/// The camera with the named noise model; throws std::invalid_argument for an unknown one.
SimulatedCameraSettings cameraWithNoise(const std::string& noise_model);

/// A peer's frame-to-frame odometry on the same rendered frames: each depth image in, its row out.
struct PeerOdometry
{
  std::string method;
  std::function<void(const RenderedFrame& frame, const CameraIntrinsics& intrinsics, double stamp)> frame;
  /// The camera poses it estimated, the first frame's at the identity, and its time per frame (ms).
  std::function<Trajectory()> trajectory;
  std::function<double()> milliseconds;
};

/// Which frames of a 30 Hz camera a simulated run plays.
struct Playback
{
  /// What every run starts from (--config); each run then sets its method, local model, weight
  /// and loop closure.
  PipelineSettings settings;
  /// Frames played; 0 = the whole path.
  int frames = 0;
  /// Every step-th frame (1 = all of them, at 30 Hz).
  int step = 1;
  /// Also run every method with loop closure off.
  bool loop_closure_off = true;
  /// The odometry's local models to compare (odometry/local_model/type); the setting column names
  /// them when there is more than one.
  std::vector<LocalModelType> local_models = {PipelineSettings().odometry.local_model.type};
  /// The icp/photometric_weight values to compare, each a run of every method and local model, all
  /// with the rendered color image; empty = one run at the weight of `settings` without color. The setting
  /// column names the weight.
  std::vector<double> photometric_weights;
  /// The kinect noise model's color_offset (s) when finite, else the model's own; the input column
  /// names it.
  double color_offset = std::nan("");

  /// The frames played of a path lasting `duration` seconds.
  int framesFor(double duration) const;
};

/// The rows of one path and noise model: the frames of `playback` rendered once (with the kinect
/// model's rolling shutter: each row at its own time, the truth the middle row's) and played through a
/// MappingPipeline (playback.settings) per method and local model, with loop closure on (and off);
/// then through each peer.
std::vector<Row> simulatedRows(const std::string& path_name, const std::string& noise_model,
                               const std::vector<RegistrationMethod>& methods, const Playback& playback,
                               const std::vector<PeerOdometry>& peers);

/// ATE (rigid alignment), RPE over 1 s and the end-point drift of `estimate` against `truth`, into
/// `row`; what cannot be computed (too few poses) stays NaN.
void addTrajectoryErrors(const Trajectory& truth, const Trajectory& estimate, Row* row);
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
