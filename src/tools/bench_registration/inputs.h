#pragma once
// The pairs every method registers: Kinect captures of the data folder, the milk carton moved by known
// motions, simulated frames with exact ground truth.
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "../bench_common.h"

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
struct Pair
{
  std::string name;
  CloudNormal::Ptr target;
  CloudNormal::Ptr source;
  Isometry init = Isometry::Identity();
  bool has_truth = false;
  Isometry truth = Isometry::Identity();
};

// Settings every method shares within a set of pairs.
struct PairSet
{
  std::string name;
  std::string description;
  double voxel = 0.01;
  double max_correspondence_distance = 0.10;
  // Our ICP refits the target's planes over this radius (its setting for the resolution).
  double target_plane_radius = 0.04;
  std::vector<Pair> pairs;
};

struct SimulatedFrames
{
  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  RenderedFrame frame;

  // The organized cloud of frame `index` of the scripted path at 30 Hz.
  Cloud::Ptr cloud(int index, double* depth_to_cloud_ms = nullptr);

  static Isometry pose(int index) { return scriptedCameraPose(index / 30.0); }
};

/// Consecutive frames of the grabber sequence, without ground truth.
PairSet grabberPairs(const std::string& data, double voxel);

/// Consecutive pcl/pairwise captures, without ground truth.
PairSet pairwisePairs(const std::string& data, double voxel);

/// The milk carton moved by known motions against itself.
PairSet milkPairs(const std::string& data);

/// Simulated frames `gap` apart on the scripted path.
PairSet simulatedPairs(SimulatedFrames& sim, int gap, int count, double voxel);
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
