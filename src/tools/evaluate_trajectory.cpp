// Evaluates an estimated camera trajectory against ground truth, both in the TUM RGB-D format,
// with the definitions of the TUM benchmark's evaluate_ate.py and evaluate_rpe.py, and can plot
// a top view of both (nodes/plot_trajectory).
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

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

// The plot is drawn by nodes/plot_trajectory (matplotlib), installed beside this executable in
// devel and install space alike.
std::string plotScriptPath()
{
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  const std::filesystem::path script = (error ? std::filesystem::path(".") : self.parent_path()) / "plot_trajectory";
  if (access(script.c_str(), X_OK) != 0)
    throw std::runtime_error("cannot plot: " + script.string() + " is missing (it is installed with the package)");
  return script.string();
}

// Runs the script on the trajectory files with the alignment and the matched positions (through a
// temporary file), without a shell, so that any path is passed as it is.
void plotTrajectories(const Options& options, const Trajectory& ground_truth, const Trajectory& estimate,
                      const AteResult& ate, const std::string& title)
{
  const std::string script = plotScriptPath();
  const char* tmpdir = std::getenv("TMPDIR");
  std::string pairs_path = std::string(tmpdir && *tmpdir ? tmpdir : "/tmp") + "/evaluate_trajectory_pairs_XXXXXX";
  const int fd = mkstemp(pairs_path.data());
  if (fd < 0)
    throw std::runtime_error("cannot create a temporary file " + pairs_path + ": " + std::strerror(errno));
  FILE* pairs = fdopen(fd, "w");
  if (!pairs)
  {
    close(fd);
    std::remove(pairs_path.c_str());
    throw std::runtime_error("cannot write the temporary file " + pairs_path);
  }
  for (const Match& match : ate.matches)
  {
    const Eigen::Vector3d g = ground_truth[match.first].pose.translation();
    const Eigen::Vector3d e = ate.T_gt_est * estimate[match.second].pose.translation();
    std::fprintf(pairs, "%.9g %.9g %.9g %.9g %.9g %.9g\n", g.x(), g.y(), g.z(), e.x(), e.y(), e.z());
  }
  const bool written = std::fflush(pairs) == 0 && !std::ferror(pairs);
  std::fclose(pairs);
  struct RemoveFile
  {
    std::string path;
    ~RemoveFile() { std::remove(path.c_str()); }
  } remove_pairs{pairs_path};
  if (!written)
    throw std::runtime_error("cannot write the temporary file " + pairs_path);

  std::vector<std::string> arguments = {script, options.ground_truth_path, options.estimate_path,
                                        "--output", options.plot_path, "--pairs", pairs_path, "--title", title,
                                        "--transform"};
  const Eigen::Matrix4d transform = ate.T_gt_est.matrix();
  for (int row = 0; row < 4; ++row)
    for (int column = 0; column < 4; ++column)
      arguments.push_back(formatNumber("%.17g", transform(row, column)));
  if (!options.plot_axes.empty())
    arguments.insert(arguments.end(), {"--axes", options.plot_axes});
  std::vector<char*> argv;
  argv.reserve(arguments.size() + 1);
  for (std::string& argument : arguments)
    argv.push_back(argument.data());
  argv.push_back(nullptr);

  pid_t pid = 0;
  const int spawn_error = posix_spawn(&pid, script.c_str(), nullptr, nullptr, argv.data(), environ);
  if (spawn_error != 0)
    throw std::runtime_error("cannot run " + script + ": " + std::strerror(spawn_error));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR)
      throw std::runtime_error("waiting for " + script + ": " + std::strerror(errno));
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("the plot was not written: " + script + " failed");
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
      plotTrajectories(options, ground_truth, estimate, ate, title);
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
