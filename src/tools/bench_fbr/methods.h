#pragma once
// The registration methods compared: ours, the paper's PCL recipe, PCL's SampleConsensusPrerejective
// and Open3D's FPFH + RANSAC (when built with it); PCL's and Open3D's headers stay in the .cpp.
#include <string>
#include <vector>

#include <kinect_mapping/features.h>

#include "inputs.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
/// The voxel the methods are compared at (sections 0, 2 and 3).
constexpr double kMainVoxel = 0.01;

// The PCL tutorials' NARF support size.
constexpr float kNarfSupportSize = 0.2f;

// PCL's SampleConsensusPrerejective: iterations and the keypoint grid, in voxels.
constexpr int kPrerejectiveIterations = 10000;
constexpr double kPrerejectiveKeypointVoxels = 5.0;

#ifdef KINECT_MAPPING_HAVE_OPEN3D
// Open3D's voxel, in ours.
constexpr double kOpen3dVoxelFactor = 3.0;
#endif

struct Outcome
{
  Isometry T = Isometry::Identity();
  bool converged = false;
  int inliers = 0;
  double ms = 0.0;
  std::string note;
};

/// Our features and RANSAC (FbrSettings), optionally refined by our ICP.
Outcome ours(const Pair& pair, double voxel, DescriptorType descriptor, bool refine_with_icp = false);

/// The paper's recipe: NARF keypoints, PFH / FPFH / NARF descriptors, PCL's correspondence rejection.
Outcome pclRecipe(const Pair& pair, double voxel, DescriptorType descriptor);

/// pcl::SampleConsensusPrerejective on PCL's FPFH at uniform keypoints.
Outcome pclPrerejective(const Pair& pair, double voxel);

#ifdef KINECT_MAPPING_HAVE_OPEN3D
/// Open3D's global registration recipe.
Outcome open3dRansac(const Pair& pair, double voxel);
#endif

// The reference motion of a pair without ground truth: our ICP from each estimate (and the identity);
// the converged run with the highest fitness wins.
Isometry referenceFor(const Pair& pair, const std::vector<Isometry>& estimates);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
