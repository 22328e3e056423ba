#include "statistics.h"

#include <algorithm>
#include <exception>
#include <numeric>

#include <kinect_mapping/trajectory.h>

namespace kinect_mapping
{
namespace map_bag
{
double median(std::vector<double> values)
{
  if (values.empty()) return 0.0;
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  const double upper = values[middle];
  if (values.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + middle));
}

Accuracy evaluate(const RunResult& run)
{
  Accuracy accuracy;
  if (run.groundtruth.empty()) return accuracy;
  try
  {
    const AteResult ate = computeAte(run.groundtruth, run.trajectory);
    accuracy.matches = ate.matches.size();
    accuracy.ate_rmse = ate.rmse;
    accuracy.ate_max = ate.max;
    accuracy.odometry_ate_rmse = computeAte(run.groundtruth, run.odometry_trajectory).rmse;
    accuracy.available = true;
  }
  catch (const std::exception& error)
  {
    accuracy.problem = error.what();
  }
  return accuracy;
}

double mean(const std::vector<double>& values)
{
  return values.empty() ? 0.0 : std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

double maximum(const std::vector<double>& values)
{
  return values.empty() ? 0.0 : *std::max_element(values.begin(), values.end());
}

Summary summarize(const RunResult& run)
{
  Summary summary;
  summary.frames = run.frames.size();
  std::vector<double> totals;
  for (const FrameStats& frame : run.frames)
  {
    summary.tracked += frame.tracked ? 1 : 0;
    summary.skipped += frame.skipped ? 1 : 0;
    totals.push_back(frame.times.total);
  }
  if (!totals.empty())
  {
    summary.ms_mean = std::accumulate(totals.begin(), totals.end(), 0.0) / totals.size();
    summary.ms_median = median(totals);
    summary.ms_max = *std::max_element(totals.begin(), totals.end());
  }
  summary.fps = run.wall_seconds > 0.0 ? summary.frames / run.wall_seconds : 0.0;
  return summary;
}
}  // namespace map_bag
}  // namespace kinect_mapping
