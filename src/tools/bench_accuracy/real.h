#pragma once
// The real inputs of the data folder, which have no reliable reference poses: chained-consistency
// checks on consecutive triples, and slambook2's approximate poses as a coarse reference.
#include <string>
#include <vector>

#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/verified_registration.h>

#include "table.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
/// For each consecutive triple A, B, C of pcl/pairwise, the grabber sequence (TIFF depth) and
/// slambook2/ch5_rgbd: A→B, B→C and A→C registered as the odometry registers a frame against its
/// keyframe (registerVerified from the identity, the pipeline's default settings), a row per triple
/// and method with the inconsistency of T_AC against T_AB·T_BC. Then, per method, slambook2's
/// consecutive registrations chained into a trajectory against its pose.txt, labelled as the coarse
/// reference it is. A sequence missing from `data` is skipped with a warning.
/// Every registration starts from `base` (--config). With `photometric_weights`, the sequences with color (not pcl/pairwise) are read with it and
/// registered once per icp/photometric_weight, the setting column naming it.
std::vector<Row> realRows(const std::string& data, const std::vector<RegistrationMethod>& methods,
                          const PipelineSettings& base, const std::vector<double>& photometric_weights = {});
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
