#pragma once
// The per-stage timing of the per-frame odometry path on simulated frames.
#include <sstream>
#include <string>
#include <vector>

#include <kinect_mapping/pipeline.h>

#include "inputs.h"

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
struct OdometryStageTimes
{
  std::vector<double> depth_to_cloud, downsample, registration, odometry_path, total, keyframe_registration;
  // CPU time of the whole process per frame (both threads): unlike the wall clock, barely
  // inflated when other processes share the cores.
  std::vector<double> cpu;
  std::vector<double> error_m, error_deg;
  double path_length_m = 0.0;
  size_t map_points = 0;
  int frames = 0;
  int keyframes = 0;
  int lost = 0;
};

// The per-frame path exactly as the nodelets and map_bag run it: the mapping pipeline (depth
// image to cloud, normals and voxel grid in one pass, odometry against the keyframe with a
// constant-velocity guess, map insertion on keyframes). Frames that became keyframes also
// prepared the next target and are shown apart as well as in the totals.
OdometryStageTimes odometryPath(SimulatedFrames& sim, int frames, const PipelineSettings& settings);

struct OdometryConfiguration
{
  std::string name;
  PipelineSettings settings;
};

// The defaults, and the denser, slower voxel pass over every pixel, side by side on the same frames.
std::vector<OdometryConfiguration> odometryConfigurations();

/// Appends the table of the stage times of every configuration.
void stageTable(std::ostringstream& md, const std::vector<OdometryConfiguration>& configurations,
                const std::vector<OdometryStageTimes>& times, int frames);
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
