#pragma once
// bench_accuracy's command line.
#include <cmath>
#include <string>
#include <vector>

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
/// Frames played by default: every kDefaultStep-th, which keeps the default run within minutes.
constexpr int kDefaultStep = 3;

struct Options
{
  bool quick = false;
  /// Frames per simulated run from the path's start; 0 = the run's default.
  int frames = 0;
  /// Every step-th frame of the 30 Hz camera; 0 = the run's default.
  int step = 0;
  std::vector<std::string> paths, noise_models, methods, local_models;
  /// icp/photometric_weight values to compare, each run with the color images; empty = the
  /// default settings without color, as the rows always were.
  std::vector<double> photometric_weights;
  /// The kinect noise model's color_offset (s); NaN = the model's own.
  double color_offset = std::nan("");
  /// Parameters in the sections of config/mapping.yaml every run starts from; empty = the defaults.
  std::string config;
  std::string data = "../shared/data";
  std::string out;
  /// The command line as typed, for the report's header.
  std::string command;
};

/// The flags of argv; throws UsageError on a bad command line (an unknown path, noise model or
/// method included).
Options parseOptions(int argc, char** argv);
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
