#pragma once
// The numbers of a run: frame counts and timing, the ATE against the ground truth.
#include <cstddef>
#include <string>
#include <vector>

#include "run_result.h"

namespace kinect_mapping
{
namespace map_bag
{
/// The median; 0 for no values.
double median(std::vector<double> values);

// The trajectories against the ground truth.
struct Accuracy
{
  bool available = false;
  std::string problem;  // why not, when there is ground truth
  size_t matches = 0;
  double ate_rmse = 0.0;
  double ate_max = 0.0;
  double odometry_ate_rmse = 0.0;
};

/// The ATE of the run's trajectories; unavailable without ground truth or when it does not match.
Accuracy evaluate(const RunResult& run);

/// The mean; 0 for no values.
double mean(const std::vector<double>& values);

/// The largest value; 0 for no values.
double maximum(const std::vector<double>& values);

struct Summary
{
  size_t frames = 0;
  size_t tracked = 0;
  size_t skipped = 0;
  double fps = 0.0;
  double ms_mean = 0.0;
  double ms_median = 0.0;
  double ms_max = 0.0;
};

/// The frame counts and timing of a run.
Summary summarize(const RunResult& run);
}  // namespace map_bag
}  // namespace kinect_mapping
