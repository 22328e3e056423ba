#pragma once
// The pairs the methods register: real Kinect captures (moved by known motions, consecutive, an object
// in its scene) and simulated frames with exact ground truth.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "../bench_common.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
// A capture as read from disk, prepared per voxel size on demand.
struct Capture
{
  Cloud::ConstPtr cloud;
  // Organized frames go through the chain's path (image-neighbour normals, then the voxel grid);
  // unorganized clouds through the voxel grid and a neighbour-search normal.
  bool organized = true;
  mutable std::map<double, CloudNormal::Ptr> prepared;

  const CloudNormal::Ptr& at(double voxel) const;
};
using CapturePtr = std::shared_ptr<const Capture>;

struct Pair
{
  std::string name;
  CapturePtr target, source;
  // T_target_source; for pairs without ground truth a reference found by ICP (see referenceFor).
  Isometry truth = Isometry::Identity();
  bool has_truth = false;
  // An object a few centimetres across: our features get radii of its size instead of a room's.
  bool object_scale = false;
};

struct PairSet
{
  std::string name;
  std::string description;
  bool real = true;
  std::vector<Pair> pairs;
};

struct Frame
{
  std::string name;
  Cloud::ConstPtr cloud;
  CameraIntrinsics intrinsics;
};

struct SimulatedFrames
{
  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  RenderedFrame frame;

  // The organized cloud of frame `index` of the scripted path at 30 Hz (noise on).
  Cloud::Ptr cloud(int index);

  static Isometry pose(int index) { return scriptedCameraPose(index / 30.0); }
};

/// Real frames of the data folder: pcl/pairwise captures 1, 3, 5, a grabber frame and two object scenes.
std::vector<Frame> realFrames(const std::string& data);

/// Each frame against its own points seen from a camera moved by a known motion.
PairSet knownMotionPairs(const std::vector<Frame>& frames, int per_frame);

/// Consecutive real frames, without ground truth.
PairSet consecutivePairs(const std::string& data);

/// The milk carton moved by known motions (rotations from min_deg to max_deg, translations from
/// min_m to max_m) against its whole scene.
PairSet milkPairs(const std::string& data, int count, double min_deg, double max_deg, double min_m, double max_m);

/// Frames of different scenes against each other: no answer is right.
PairSet noOverlapPairs(const std::string& data);

/// Simulated frames `gap` apart on the scripted path.
PairSet simulatedPairs(SimulatedFrames& sim, int gap, int count);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
