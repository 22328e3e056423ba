// Evaluates an estimated camera trajectory against ground truth, both in the TUM RGB-D format,
// with the definitions of the TUM benchmark's evaluate_ate.py and evaluate_rpe.py, and can plot
// a top view of both.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/trajectory.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: evaluate_trajectory GROUNDTRUTH.txt ESTIMATE.txt [options]\n"
    "\n"
    "Both files: TUM trajectory format, one 'timestamp tx ty tz qx qy qz qw' per line, '#' comments.\n"
    "Poses are matched by timestamp (greedy, as TUM associate.py), the estimate is aligned to the\n"
    "ground truth by a rigid transform (no scale), then:\n"
    "  ATE  absolute trajectory error of the positions: rmse, mean, median, std, min, max (m)\n"
    "  RPE  relative pose error over pose pairs DELTA seconds apart: translation (m) and\n"
    "       rotation (deg), rmse and mean (TUM evaluate_rpe.py --fixed_delta)\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Exit status: 0 success (RPE is reported n/a when the trajectories are shorter than DELTA),\n"
    "1 bad input or too little overlap, 2 bad command line.\n";

struct Options
{
  std::string ground_truth_path;
  std::string estimate_path;
  std::string plot_path;
  std::string plot_axes;
  double max_difference = 0.02;
  double offset = 0.0;
  double delta = 1.0;
  bool json = false;
};


Options parseOptions(int argc, char** argv)
{
  Options options;
  const std::vector<std::string> positional =
      CommandLine(kUsage,
                  {Flag::number("--max-difference", "S", "largest stamp difference of a match (default 0.02 s)",
                                &options.max_difference),
                   Flag::number("--offset", "S", "time offset added to the estimate's stamps (default 0)",
                                &options.offset),
                   Flag::number("--delta", "S", "RPE pair spacing (default 1.0 s)", &options.delta),
                   Flag::text("--plot", "OUT.png", "top view of ground truth and aligned estimate", &options.plot_path),
                   Flag::text("--plot-axes", "AB",
                              "plane of the plot: xy, xz or yz (default: the two axes along which\n"
                              "the ground truth spreads most)",
                              &options.plot_axes),
                   Flag::toggle("--json", "print one JSON line instead of the text report", &options.json)},
                  kEpilogue, 22)
          .allowArguments()
          .parse(argc, argv);
  if (positional.size() != 2)
    throw UsageError("expected GROUNDTRUTH.txt and ESTIMATE.txt, got " + std::to_string(positional.size()) +
                     " file argument(s)");
  options.ground_truth_path = positional[0];
  options.estimate_path = positional[1];
  if (options.max_difference <= 0.0)
    throw UsageError("--max-difference must be positive");
  if (options.delta <= 0.0)
    throw UsageError("--delta must be positive");
  if (!options.plot_axes.empty() && options.plot_axes != "xy" && options.plot_axes != "xz" &&
      options.plot_axes != "yz")
    throw UsageError("--plot-axes must be xy, xz or yz");
  return options;
}

std::string formatNumber(const char* format, double value)
{
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

// Smallest 1, 2 or 5 times a power of ten that splits `range` into at most `max_ticks` steps.
double tickStep(double range, int max_ticks)
{
  const double raw = range / std::max(max_ticks, 1);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double factor : {1.0, 2.0, 5.0, 10.0})
    if (factor * power >= raw)
      return factor * power;
  return 10.0 * power;
}

void plotTopView(const std::string& path, const std::string& axes_option, const Trajectory& ground_truth,
                 const Trajectory& estimate, const AteResult& ate, const std::string& title)
{
  // Axes of the plot: the two along which the ground truth spreads most, unless asked.
  int axis_a = 0, axis_b = 1;
  if (!axes_option.empty())
  {
    axis_a = axes_option[0] - 'x';
    axis_b = axes_option[1] - 'x';
  }
  else
  {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), variance = Eigen::Vector3d::Zero();
    for (const StampedPose& pose : ground_truth)
      mean += pose.pose.translation();
    mean /= static_cast<double>(ground_truth.size());
    for (const StampedPose& pose : ground_truth)
      variance += (pose.pose.translation() - mean).cwiseAbs2();
    int smallest = 0;
    variance.minCoeff(&smallest);
    axis_a = smallest == 0 ? 1 : 0;
    axis_b = smallest == 2 ? 1 : 2;
  }

  std::vector<Eigen::Vector2d> gt_points, est_points;
  auto project = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d(p[axis_a], p[axis_b]); };
  Trajectory gt_sorted = ground_truth, est_sorted = estimate;
  auto by_time = [](const StampedPose& a, const StampedPose& b) { return a.timestamp < b.timestamp; };
  std::stable_sort(gt_sorted.begin(), gt_sorted.end(), by_time);
  std::stable_sort(est_sorted.begin(), est_sorted.end(), by_time);
  for (const StampedPose& pose : gt_sorted)
    gt_points.push_back(project(pose.pose.translation()));
  for (const StampedPose& pose : est_sorted)
    est_points.push_back(project(ate.T_gt_est * pose.pose.translation()));

  Eigen::Vector2d low = gt_points.front(), high = gt_points.front();
  for (const auto* points : {&gt_points, &est_points})
    for (const Eigen::Vector2d& p : *points)
    {
      low = low.cwiseMin(p);
      high = high.cwiseMax(p);
    }
  // Keep a diverged estimate from shrinking the ground truth to a dot.
  const Eigen::Vector2d gt_low = [&] {
    Eigen::Vector2d l = gt_points.front();
    for (const auto& p : gt_points)
      l = l.cwiseMin(p);
    return l;
  }();
  const Eigen::Vector2d gt_high = [&] {
    Eigen::Vector2d h = gt_points.front();
    for (const auto& p : gt_points)
      h = h.cwiseMax(p);
    return h;
  }();
  const double gt_extent = std::max((gt_high - gt_low).maxCoeff(), 0.1);
  low = low.cwiseMax((gt_low.array() - 2.0 * gt_extent).matrix());
  high = high.cwiseMin((gt_high.array() + 2.0 * gt_extent).matrix());
  const Eigen::Vector2d center = 0.5 * (low + high);
  const double extent = std::max((high - low).maxCoeff(), 0.1) * 1.08;

  const int width = 900, height = 760;
  const int left = 84, right = width - 20, top = 40, bottom = height - 50;
  const double scale = std::min((right - left) / extent, (bottom - top) / extent);
  const Eigen::Vector2d view_low = center - 0.5 * Eigen::Vector2d((right - left) / scale, (bottom - top) / scale);
  const Eigen::Vector2d view_high = center + 0.5 * Eigen::Vector2d((right - left) / scale, (bottom - top) / scale);
  auto pixel = [&](const Eigen::Vector2d& p) {
    const double x = left + (p.x() - view_low.x()) * scale;
    const double y = bottom - (p.y() - view_low.y()) * scale;
    return std::make_pair(static_cast<int>(std::clamp(x, -1e6, 1e6)), static_cast<int>(std::clamp(y, -1e6, 1e6)));
  };

  const Rgb black{0, 0, 0}, grid{225, 225, 225}, gt_color{30, 30, 30}, est_color{220, 40, 40},
      error_color{255, 170, 170};
  Canvas canvas(width, height);
  const double step = tickStep(std::max(view_high.x() - view_low.x(), view_high.y() - view_low.y()), 8);
  const char axis_names[] = "xyz";
  // Grid lines under the data, tick marks and labels in the margins afterwards.
  auto drawTicks = [&](bool grid_lines) {
    for (int dimension = 0; dimension < 2; ++dimension)
    {
      const double first = std::ceil(view_low[dimension] / step) * step;
      for (double value = first; value <= view_high[dimension] + 1e-9; value += step)
      {
        const std::string label = formatNumber("%g", std::abs(value) < 1e-9 ? 0.0 : value);
        if (dimension == 0)
        {
          const int x = pixel(Eigen::Vector2d(value, 0)).first;
          if (grid_lines)
            canvas.line(x, top, x, bottom, grid);
          else
          {
            canvas.line(x, bottom, x, bottom + 5, black);
            canvas.text(x - Canvas::textWidth(label) / 2, bottom + 9, label, black);
          }
        }
        else
        {
          const int y = pixel(Eigen::Vector2d(0, value)).second;
          if (grid_lines)
            canvas.line(left, y, right, y, grid);
          else
          {
            canvas.line(left - 5, y, left, y, black);
            canvas.text(left - 8 - Canvas::textWidth(label), y - 3, label, black);
          }
        }
      }
    }
  };
  drawTicks(true);

  for (const Match& match : ate.matches)
  {
    const auto a = pixel(project(ground_truth[match.first].pose.translation()));
    const auto b = pixel(project(ate.T_gt_est * estimate[match.second].pose.translation()));
    canvas.line(a.first, a.second, b.first, b.second, error_color);
  }
  auto polyline = [&](const std::vector<Eigen::Vector2d>& points, Rgb color) {
    for (size_t k = 1; k < points.size(); ++k)
    {
      const auto a = pixel(points[k - 1]), b = pixel(points[k]);
      canvas.line(a.first, a.second, b.first, b.second, color, 2);
    }
  };
  polyline(gt_points, gt_color);
  polyline(est_points, est_color);
  const auto start = pixel(gt_points.front());
  canvas.rectOutline(start.first - 5, start.second - 5, start.first + 5, start.second + 5, gt_color);

  // Lines leaving the plot area are cut at its frame by clearing the margins.
  const Rgb white{255, 255, 255};
  canvas.fillRect(0, 0, width - 1, top - 1, white);
  canvas.fillRect(right + 1, 0, width - 1, height - 1, white);
  canvas.fillRect(0, top, left - 1, bottom, white);
  canvas.fillRect(0, bottom + 1, width - 1, height - 1, white);
  drawTicks(false);
  canvas.text((left + right) / 2 - 20, bottom + 26, std::string(1, axis_names[axis_a]) + " [m]", black, 2);
  canvas.text(6, (top + bottom) / 2 - 7, std::string(1, axis_names[axis_b]), black, 2);
  canvas.text(6, (top + bottom) / 2 + 12, "[m]", black, 2);
  canvas.rectOutline(left, top, right, bottom, black);
  canvas.text(left, 12, title, black, 2);

  const std::pair<Rgb, const char*> entries[] = {
    {gt_color, "ground truth"}, {est_color, "estimate (aligned)"}, {error_color, "position error"}};
  int legend_text_width = 0;
  for (const auto& entry : entries)
    legend_text_width = std::max(legend_text_width, Canvas::textWidth(entry.second, 2));
  const int legend_x = left + 12, legend_y = top + 12;
  const int legend_right = legend_x + 20 + legend_text_width + 6, legend_bottom = legend_y + 22 * 3 - 4;
  canvas.fillRect(legend_x - 6, legend_y - 6, legend_right, legend_bottom, white);
  canvas.rectOutline(legend_x - 6, legend_y - 6, legend_right, legend_bottom, black);
  for (int k = 0; k < 3; ++k)
  {
    const int y = legend_y + 22 * k;
    canvas.fillRect(legend_x, y, legend_x + 12, y + 12, entries[k].first);
    canvas.text(legend_x + 20, y, entries[k].second, black, 2);
  }
  canvas.writePng(path);
}

void printReport(const Options& options, size_t gt_poses, size_t est_poses, const AteResult& ate,
                 const RpeResult* rpe, const std::string& rpe_error)
{
  if (options.json)
  {
    std::printf("{\"ground_truth_poses\":%zu,\"estimate_poses\":%zu,\"matched_poses\":%zu,"
                "\"max_difference_s\":%.6g,\"ate\":{\"rmse_m\":%.9g,\"mean_m\":%.9g,\"median_m\":%.9g,"
                "\"std_m\":%.9g,\"min_m\":%.9g,\"max_m\":%.9g},",
                gt_poses, est_poses, ate.matches.size(), options.max_difference, ate.rmse, ate.mean, ate.median,
                ate.std_dev, ate.min, ate.max);
    if (rpe)
      std::printf("\"rpe\":{\"delta_s\":%.6g,\"pairs\":%zu,\"translation_rmse_m\":%.9g,\"translation_mean_m\":%.9g,"
                  "\"translation_median_m\":%.9g,\"translation_max_m\":%.9g,\"rotation_rmse_deg\":%.9g,"
                  "\"rotation_mean_deg\":%.9g,\"rotation_median_deg\":%.9g,\"rotation_max_deg\":%.9g}}\n",
                  options.delta, rpe->pairs.size(), rpe->translation_rmse, rpe->translation_mean,
                  rpe->translation_median, rpe->translation_max, rpe->rotation_rmse_deg, rpe->rotation_mean_deg,
                  rpe->rotation_median_deg, rpe->rotation_max_deg);
    else
    {
      std::string escaped;
      for (const char c : rpe_error)
      {
        if (c == '"' || c == '\\')
          escaped += '\\';
        escaped += c;
      }
      std::printf("\"rpe\":null,\"rpe_error\":\"%s\"}\n", escaped.c_str());
    }
    return;
  }
  std::printf("poses              ground truth %zu, estimate %zu, matched %zu (max difference %.3f s)\n", gt_poses,
              est_poses, ate.matches.size(), options.max_difference);
  std::printf("ate_rmse           %.6f m\n", ate.rmse);
  std::printf("ate_mean           %.6f m\n", ate.mean);
  std::printf("ate_median         %.6f m\n", ate.median);
  std::printf("ate_std            %.6f m\n", ate.std_dev);
  std::printf("ate_min            %.6f m\n", ate.min);
  std::printf("ate_max            %.6f m\n", ate.max);
  if (!rpe)
  {
    std::printf("rpe                n/a: %s\n", rpe_error.c_str());
    return;
  }
  std::printf("rpe_pairs          %zu (delta %.3f s)\n", rpe->pairs.size(), options.delta);
  std::printf("rpe_trans_rmse     %.6f m\n", rpe->translation_rmse);
  std::printf("rpe_trans_mean     %.6f m\n", rpe->translation_mean);
  std::printf("rpe_rot_rmse       %.4f deg\n", rpe->rotation_rmse_deg);
  std::printf("rpe_rot_mean       %.4f deg\n", rpe->rotation_mean_deg);
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("evaluate_trajectory", argc, argv, parseOptions, &options)) return 2;
  try
  {
    const Trajectory ground_truth = readTumTrajectory(options.ground_truth_path);
    const Trajectory estimate = readTumTrajectory(options.estimate_path);
    if (ground_truth.empty())
      throw std::runtime_error(options.ground_truth_path + ": no poses");
    if (estimate.empty())
      throw std::runtime_error(options.estimate_path + ": no poses");

    AteSettings ate_settings;
    ate_settings.max_difference = options.max_difference;
    ate_settings.offset = options.offset;
    const AteResult ate = computeAte(ground_truth, estimate, ate_settings);

    RpeSettings rpe_settings;
    rpe_settings.delta = options.delta;
    rpe_settings.offset = options.offset;
    RpeResult rpe;
    std::string rpe_error;
    try
    {
      rpe = computeRpe(ground_truth, estimate, rpe_settings);
    }
    catch (const std::runtime_error& error)
    {
      rpe_error = error.what();
      std::fprintf(stderr, "evaluate_trajectory: warning: %s\n", rpe_error.c_str());
    }
    const bool have_rpe = rpe_error.empty();
    printReport(options, ground_truth.size(), estimate.size(), ate, have_rpe ? &rpe : nullptr, rpe_error);

    if (!options.plot_path.empty())
    {
      std::string title = "ATE RMSE " + formatNumber("%.4f", ate.rmse) + " m";
      if (have_rpe)
        title += "   RPE " + formatNumber("%.4f", rpe.translation_rmse) + " m, " +
                 formatNumber("%.3f", rpe.rotation_rmse_deg) + " deg / " + formatNumber("%g", options.delta) +
                 " s";
      plotTopView(options.plot_path, options.plot_axes, ground_truth, estimate, ate, title);
      if (!options.json)
        std::printf("plot               %s\n", options.plot_path.c_str());
    }
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "evaluate_trajectory: %s\n", error.what());
    return 1;
  }
  return 0;
}
