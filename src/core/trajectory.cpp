#include <kinect_mapping/trajectory.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <Eigen/Geometry>

namespace kinect_mapping
{
namespace
{
[[noreturn]] void failAt(const std::string& path, size_t line, const std::string& what)
{
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

double median(std::vector<double> values)
{
  if (values.empty())
    return 0.0;
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  if (values.size() % 2 == 1)
    return values[middle];
  const double upper = values[middle];
  const double lower = *std::max_element(values.begin(), values.begin() + middle);
  return 0.5 * (lower + upper);
}

double rootMeanSquare(const std::vector<double>& values)
{
  if (values.empty())
    return 0.0;
  double sum = 0.0;
  for (const double value : values)
    sum += value * value;
  return std::sqrt(sum / values.size());
}

double mean(const std::vector<double>& values)
{
  if (values.empty())
    return 0.0;
  return std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

// Index of the element of the sorted `stamps` closest to `t`.
size_t closestIndex(const std::vector<double>& stamps, double t)
{
  const auto after = std::lower_bound(stamps.begin(), stamps.end(), t);
  if (after == stamps.begin())
    return 0;
  if (after == stamps.end())
    return stamps.size() - 1;
  const size_t index = static_cast<size_t>(after - stamps.begin());
  return (t - stamps[index - 1] <= stamps[index] - t) ? index - 1 : index;
}

Trajectory sortedByTime(const Trajectory& trajectory)
{
  Trajectory sorted = trajectory;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const StampedPose& a, const StampedPose& b) { return a.timestamp < b.timestamp; });
  return sorted;
}

std::vector<double> stampsOf(const Trajectory& trajectory)
{
  std::vector<double> stamps;
  stamps.reserve(trajectory.size());
  for (const StampedPose& pose : trajectory)
    stamps.push_back(pose.timestamp);
  return stamps;
}
}  // namespace

Trajectory readTumTrajectory(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot open for reading: " + std::strerror(errno));
  Trajectory trajectory;
  std::string line;
  size_t line_number = 0;
  while (std::getline(in, line))
  {
    ++line_number;
    const size_t comment = line.find('#');
    if (comment != std::string::npos)
      line.erase(comment);
    // associate.py accepts commas and tabs as separators too.
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream tokens(line);
    std::vector<double> values;
    std::string token;
    while (tokens >> token)
    {
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (*end != '\0')
        failAt(path, line_number, "not a number: '" + token + "'");
      if (!std::isfinite(value))
        failAt(path, line_number, "non-finite value '" + token + "'");
      values.push_back(value);
    }
    if (values.empty())
      continue;
    if (values.size() != 8)
      failAt(path, line_number,
             "expected 8 values 'timestamp tx ty tz qx qy qz qw', found " + std::to_string(values.size()));
    Eigen::Quaterniond rotation(values[7], values[4], values[5], values[6]);
    const double norm = rotation.norm();
    if (norm < 1e-6)
      failAt(path, line_number, "quaternion has zero length");
    rotation.coeffs() /= norm;
    StampedPose pose;
    pose.timestamp = values[0];
    pose.pose.linear() = rotation.toRotationMatrix();
    pose.pose.translation() = Eigen::Vector3d(values[1], values[2], values[3]);
    trajectory.push_back(pose);
  }
  if (in.bad())
    throw std::runtime_error(path + ": read error");
  return trajectory;
}

void writeTumTrajectory(const std::string& path, const Trajectory& trajectory)
{
  std::FILE* file = std::fopen(path.c_str(), "w");
  if (!file)
    throw std::runtime_error(path + ": cannot open for writing: " + std::strerror(errno));
  std::fprintf(file, "# timestamp tx ty tz qx qy qz qw\n");
  for (const StampedPose& pose : trajectory)
  {
    Eigen::Quaterniond q(pose.pose.rotation());
    if (q.w() < 0.0)
      q.coeffs() = -q.coeffs();
    const Eigen::Vector3d t = pose.pose.translation();
    std::fprintf(file, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", pose.timestamp, t.x(), t.y(), t.z(), q.x(),
                 q.y(), q.z(), q.w());
  }
  const bool failed = std::ferror(file) != 0;
  if (std::fclose(file) != 0 || failed)
    throw std::runtime_error(path + ": write failed");
}

std::vector<Match> associateTimestamps(const std::vector<double>& first, const std::vector<double>& second,
                                       double max_difference, double offset)
{
  std::vector<size_t> second_order(second.size());
  std::iota(second_order.begin(), second_order.end(), size_t{0});
  std::sort(second_order.begin(), second_order.end(), [&](size_t a, size_t b) { return second[a] < second[b]; });
  std::vector<double> shifted_second(second.size());
  for (size_t k = 0; k < second_order.size(); ++k)
    shifted_second[k] = second[second_order[k]] + offset;

  // (difference, first stamp, second stamp, first index, second index): associate.py sorts
  // candidates as (difference, a, b) tuples, so ties resolve the same way.
  std::vector<std::tuple<double, double, double, size_t, size_t>> candidates;
  for (size_t i = 0; i < first.size(); ++i)
  {
    auto it = std::lower_bound(shifted_second.begin(), shifted_second.end(), first[i] - max_difference);
    for (; it != shifted_second.end() && *it < first[i] + max_difference; ++it)
    {
      const double difference = std::abs(first[i] - *it);
      if (difference < max_difference)
      {
        const size_t j = second_order[static_cast<size_t>(it - shifted_second.begin())];
        candidates.emplace_back(difference, first[i], second[j], i, j);
      }
    }
  }
  std::sort(candidates.begin(), candidates.end());

  std::vector<bool> first_used(first.size(), false), second_used(second.size(), false);
  std::vector<Match> matches;
  for (const auto& candidate : candidates)
  {
    const size_t i = std::get<3>(candidate), j = std::get<4>(candidate);
    if (first_used[i] || second_used[j])
      continue;
    first_used[i] = second_used[j] = true;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end(), [&](const Match& a, const Match& b) {
    return std::make_pair(first[a.first], second[a.second]) < std::make_pair(first[b.first], second[b.second]);
  });
  return matches;
}

Isometry alignRigid(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target)
{
  if (source.size() != target.size())
    throw std::invalid_argument("alignRigid: source and target differ in size");
  if (source.size() < 3)
    throw std::invalid_argument("alignRigid: needs at least 3 points");
  Eigen::Matrix3Xd source_matrix(3, source.size()), target_matrix(3, target.size());
  for (size_t i = 0; i < source.size(); ++i)
  {
    source_matrix.col(static_cast<Eigen::Index>(i)) = source[i];
    target_matrix.col(static_cast<Eigen::Index>(i)) = target[i];
  }
  Isometry transform = Isometry::Identity();
  transform.matrix() = Eigen::umeyama(source_matrix, target_matrix, false);
  return transform;
}

AteResult computeAte(const Trajectory& ground_truth, const Trajectory& estimate, const AteSettings& settings)
{
  AteResult result;
  result.matches = associateTimestamps(stampsOf(ground_truth), stampsOf(estimate), settings.max_difference,
                                       settings.offset);
  if (result.matches.size() < 3)
  {
    char message[160];
    std::snprintf(message, sizeof(message), "ATE: only %zu poses match in time (need 3; max difference %g s)",
                  result.matches.size(), settings.max_difference);
    throw std::runtime_error(message);
  }
  std::vector<Eigen::Vector3d> gt_positions, est_positions;
  for (const Match& match : result.matches)
  {
    gt_positions.emplace_back(ground_truth[match.first].pose.translation());
    est_positions.emplace_back(estimate[match.second].pose.translation());
  }
  result.T_gt_est = alignRigid(est_positions, gt_positions);
  for (size_t k = 0; k < gt_positions.size(); ++k)
    result.errors.push_back((result.T_gt_est * est_positions[k] - gt_positions[k]).norm());

  result.rmse = rootMeanSquare(result.errors);
  result.mean = mean(result.errors);
  result.median = median(result.errors);
  result.min = *std::min_element(result.errors.begin(), result.errors.end());
  result.max = *std::max_element(result.errors.begin(), result.errors.end());
  double variance = 0.0;
  for (const double error : result.errors)
    variance += (error - result.mean) * (error - result.mean);
  result.std_dev = std::sqrt(variance / result.errors.size());
  return result;
}

double rotationAngle(const Isometry& transform)
{
  const Eigen::Matrix3d r = transform.linear();
  const Eigen::Vector3d axis_sin(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  // atan2 stays accurate for small angles, where acos((trace - 1) / 2) loses half the digits.
  return std::atan2(0.5 * axis_sin.norm(), 0.5 * (r.trace() - 1.0));
}

RpeResult computeRpe(const Trajectory& ground_truth, const Trajectory& estimate, const RpeSettings& settings)
{
  if (ground_truth.size() < 2 || estimate.size() < 2)
    throw std::runtime_error("RPE: both trajectories need at least 2 poses");
  const Trajectory gt = sortedByTime(ground_truth);
  const Trajectory est = sortedByTime(estimate);
  const std::vector<double> gt_stamps = stampsOf(gt), est_stamps = stampsOf(est);

  std::vector<double> gt_periods;
  for (size_t k = 1; k < gt_stamps.size(); ++k)
    gt_periods.push_back(gt_stamps[k] - gt_stamps[k - 1]);
  const double max_gt_gap = 2.0 * median(gt_periods);

  RpeResult result;
  for (size_t i = 0; i < est.size(); ++i)
  {
    const size_t j = closestIndex(est_stamps, est_stamps[i] + settings.delta);
    if (j == est.size() - 1 || j <= i)
      continue;
    const double t_i = est_stamps[i] + settings.offset, t_j = est_stamps[j] + settings.offset;
    const size_t gt_i = closestIndex(gt_stamps, t_i), gt_j = closestIndex(gt_stamps, t_j);
    if (std::abs(gt_stamps[gt_i] - t_i) > max_gt_gap || std::abs(gt_stamps[gt_j] - t_j) > max_gt_gap)
      continue;
    const Isometry gt_motion = gt[gt_i].pose.inverse() * gt[gt_j].pose;
    const Isometry est_motion = est[i].pose.inverse() * est[j].pose;
    const Isometry error = gt_motion.inverse() * est_motion;
    result.pairs.emplace_back(i, j);
    result.translation_errors.push_back(error.translation().norm());
    result.rotation_errors.push_back(rotationAngle(error));
  }
  if (result.pairs.size() < 2)
  {
    char message[160];
    std::snprintf(message, sizeof(message), "RPE: only %zu pose pairs %g s apart overlap the ground truth (need 2)",
                  result.pairs.size(), settings.delta);
    throw std::runtime_error(message);
  }

  constexpr double kDegreesPerRadian = 180.0 / M_PI;
  result.translation_rmse = rootMeanSquare(result.translation_errors);
  result.translation_mean = mean(result.translation_errors);
  result.translation_median = median(result.translation_errors);
  result.translation_max = *std::max_element(result.translation_errors.begin(), result.translation_errors.end());
  result.rotation_rmse_deg = kDegreesPerRadian * rootMeanSquare(result.rotation_errors);
  result.rotation_mean_deg = kDegreesPerRadian * mean(result.rotation_errors);
  result.rotation_median_deg = kDegreesPerRadian * median(result.rotation_errors);
  result.rotation_max_deg =
      kDegreesPerRadian * *std::max_element(result.rotation_errors.begin(), result.rotation_errors.end());
  return result;
}
}  // namespace kinect_mapping
