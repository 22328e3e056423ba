// Registers one pair of point clouds with the core's ICP, FBR or FBR followed by ICP, and prints the
// result as one JSON line: the tool behind the benchmarks, and for debugging a pair that failed.
//
// The clouds go through the preprocessing of the mapping chain: an organized cloud (a depth
// camera's image) gets image-neighbour normals and is then downsampled, as the nodelets do; an
// unorganized one is downsampled and gets normals from a neighbour search.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/console/print.h>

#include <kinect_mapping/pipeline.h>

#include "bench_common.h"
#include "command_line.h"
#include "json_text.h"
#include "yaml_parameters.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: register_pair --source S.pcd --target T.pcd [options]\n"
    "\n"
    "Registers S onto T and prints one JSON line on stdout:\n"
    "  {\"T_target_source\": [16 numbers, row-major], \"converged\": true, \"time_ms\": ..., \"preprocess_ms\": ...,\n"
    "   \"inliers\": ..., \"fitness\": ..., \"degenerate\": false, \"reason\": \"\", ...}\n"
    "T_target_source maps source points into the target frame (p_target = T * p_source). time_ms is the\n"
    "registration alone (for ICP including the target's search structures), preprocess_ms the downsampling,\n"
    "normals and features of both clouds. A registration that fails is still a result: converged is false\n"
    "and reason says why. converged means verified: the result passed the check against both clouds\n"
    "(overlap, free_space; for fbr and fbr_icp also no other pose fitting nearly as well, runner_up_score),\n"
    "whose figures are printed whatever the outcome; verification_reason says why a check failed.\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Unlike map_bag, no range filter applies unless the config sets downsample/min_range or max_range:\n"
    "a PCD is not necessarily a Kinect frame seen from its own origin.\n"
    "Exit status: 0 a result was printed, 1 bad input (file, config), 2 bad command line.\n";

struct Options
{
  std::string source;
  std::string target;
  std::string method;
  std::string config;
  Isometry init = Isometry::Identity();
  double voxel = 0.0;  // 0: from the config
  bool has_viewpoint = false;
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
};

// Whitespace- or comma-separated finite numbers.
std::vector<double> parseNumbers(const std::string& flag, const std::string& text)
{
  std::string spaced = text;
  for (char& c : spaced)
    if (c == ',' || c == '[' || c == ']' || c == ';') c = ' ';
  std::istringstream in(spaced);
  std::vector<double> numbers;
  std::string word;
  while (in >> word) numbers.push_back(numberFlag(flag, word.c_str()));
  return numbers;
}

Isometry parseInit(const std::string& text)
{
  const std::vector<double> numbers = parseNumbers("--init", text);
  if (numbers.size() != 16)
    throw UsageError("--init expects 16 numbers (a 4x4 matrix, row-major), got " + std::to_string(numbers.size()));
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) M(i / 4, i % 4) = numbers[i];
  if (!M.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-6))
    throw UsageError("--init: the last row must be 0 0 0 1");
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  // Printed matrices carry a few digits only; a rotation off by more is not one.
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 || R.determinant() < 0.0)
    throw UsageError("--init: the upper-left 3x3 block is not a rotation");
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

Options parseOptions(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--source", "S.pcd",
                  "cloud to move (XYZ, XYZRGB or XYZRGBA; organized or not; NaNs are skipped)", &options.source),
       Flag::text("--target", "T.pcd", "cloud to align to", &options.target),
       Flag::text("--method", "M", "icp | fbr | fbr_icp (default: odometry/method of the config, icp)",
                  &options.method),
       Flag::custom("--init", "\"16 numbers\"",
                    "initial T_target_source, row-major (default identity); ICP starts from it,\n"
                    "fbr_icp falls back to it when no FBR hypothesis verifies",
                    [&](const char* value) { options.init = parseInit(value); }),
       Flag::custom("--voxel", "M",
                    "downsampling voxel edge (m), also the features' and FBR's resolution\n"
                    "(default: downsample/voxel_size of the config, 0.01)",
                    [&](const char* value) {
                      options.voxel = numberFlag("--voxel", value);
                      if (!(options.voxel >= 1e-4 && options.voxel <= 10.0))
                        throw UsageError("--voxel must be in [0.0001, 10] m");
                    }),
       Flag::custom("--viewpoint", "\"X Y Z\"",
                    "where normals of unorganized clouds point to (default: the PCD's VIEWPOINT)",
                    [&](const char* value) {
                      const std::vector<double> xyz = parseNumbers("--viewpoint", value);
                      if (xyz.size() != 3) throw UsageError("--viewpoint expects 3 numbers");
                      options.viewpoint = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]).cast<float>();
                      options.has_viewpoint = true;
                    }),
       Flag::text("--config", "FILE.yaml",
                  "parameters, the sections of config/mapping.yaml as map_bag reads them;\n"
                  "also downsample/normal_radius and downsample/normal_min_neighbours for\n"
                  "unorganized clouds (default radius: 2.5 voxels)",
                  &options.config)},
      kEpilogue);
  command_line.parse(argc, argv);
  if (options.source.empty()) throw UsageError("--source S.pcd is required");
  if (options.target.empty()) throw UsageError("--target T.pcd is required");
  RegistrationMethod method;
  if (!options.method.empty() && !parseRegistrationMethod(options.method, &method))
    throw UsageError("--method must be icp, fbr or fbr_icp, got '" + options.method + "'");
  return options;
}

// ---- Settings -------------------------------------------------------------------------------

struct Settings
{
  PipelineSettings pipeline;
  NormalSettings normals;
};

Settings loadSettings(const Options& options)
{
  Settings settings;
  settings.pipeline.downsample.min_range = 0.0;
  settings.pipeline.downsample.max_range = 1e9;
  settings.normals.radius = 0.0;  // 0: derived from the voxel size below
  if (!options.config.empty())
  {
    const YamlParameters yaml(options.config);
    std::vector<std::string> problems = readPipelineSettings(yaml, &settings.pipeline);
    const std::vector<std::string> normal_problems =
        readNormalSettings(SectionParameters(yaml, "downsample"), &settings.normals);
    problems.insert(problems.end(), normal_problems.begin(), normal_problems.end());
    checkConfig("register_pair", yaml, options.config, problems, nodeletOnlyAndColorNames());
  }
  PipelineSettings& p = settings.pipeline;
  if (!options.method.empty()) parseRegistrationMethod(options.method, &p.odometry.method);
  if (options.voxel > 0.0) p.downsample.voxel_size = p.features.voxel_size = p.odometry.fbr.voxel_size = options.voxel;
  if (!(settings.normals.radius > 0.0)) settings.normals.radius = 2.5 * p.downsample.voxel_size;
  settings.normals.num_threads = p.odometry.icp.num_threads;
  return settings;
}

// ---- Input ----------------------------------------------------------------------------------

struct Prepared
{
  CloudNormal::Ptr cloud;
  std::shared_ptr<const FeatureSet> features;  // null when the method uses none
};

// The chain's preprocessing of one cloud; features only when the method uses them.
Prepared prepare(const Cloud& cloud, const Settings& settings, const Options& options, const std::string& path)
{
  Prepared out;
  const PipelineSettings& p = settings.pipeline;
  if (cloud.height > 1)
    out.cloud = downsampleWithNormals(cloud, p.normals, p.downsample);
  else
  {
    const Eigen::Vector3f viewpoint = options.has_viewpoint ? options.viewpoint : cloud.sensor_origin_.head<3>();
    out.cloud = computeNormals(*downsample(cloud, p.downsample), settings.normals, viewpoint);
  }
  if (out.cloud->empty())
  {
    char settings_text[160];
    std::snprintf(settings_text, sizeof(settings_text), "voxel %g m, range [%g, %g] m", p.downsample.voxel_size,
                  p.downsample.min_range, p.downsample.max_range);
    throw std::runtime_error(path + ": no point with a normal is left after downsampling (" + settings_text + ")");
  }
  if (p.odometry.method != RegistrationMethod::Icp)
    out.features = std::make_shared<FeatureSet>(computeFeatures(*out.cloud, p.features));
  return out;
}

// ---- Output ---------------------------------------------------------------------------------

// JSON has no NaN or infinity.
std::string jsonNumber(double value, const char* format = "%.10g")
{
  if (!std::isfinite(value)) return "null";
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("register_pair", argc, argv, parseOptions, &options)) return 2;
  try
  {
    // PCL's warnings about optional PCD fields would only clutter stderr.
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const Settings settings = loadSettings(options);
    const Cloud::Ptr source_raw = bench::loadPcd(options.source);
    const Cloud::Ptr target_raw = bench::loadPcd(options.target);
    const OdometrySettings& odometry = settings.pipeline.odometry;

    const auto preprocess_start = std::chrono::steady_clock::now();
    const Prepared source = prepare(*source_raw, settings, options, options.source);
    const Prepared target = prepare(*target_raw, settings, options, options.target);
    const double preprocess_ms = bench::millisecondsSince(preprocess_start);

    const auto start = std::chrono::steady_clock::now();
    const bool uses_features = odometry.method != RegistrationMethod::Icp;
    const RegistrationTarget registration_target(target.cloud, target.features, odometry.icp, odometry.verification);
    RegistrationResult fbr;
    const RegistrationResult result =
        registerVerified(registration_target, *source.cloud, source.features.get(), &options.init,
                         odometry.method, odometry.icp, odometry.fbr, odometry.verification, &fbr);
    const double time_ms = bench::millisecondsSince(start);

    const Eigen::Matrix4d M = result.T_target_source.matrix();
    std::string json = "{\"T_target_source\": [";
    for (int i = 0; i < 16; ++i) json += (i ? ", " : "") + jsonNumber(M(i / 4, i % 4));
    json += "], \"converged\": " + std::string(result.converged ? "true" : "false");
    json += ", \"time_ms\": " + jsonNumber(time_ms, "%.3f");
    json += ", \"preprocess_ms\": " + jsonNumber(preprocess_ms, "%.3f");
    json += ", \"inliers\": " + std::to_string(result.inliers);
    json += ", \"fitness\": " + jsonNumber(result.fitness, "%.6f");
    json += ", \"degenerate\": " + std::string(result.degenerate ? "true" : "false");
    json += ", \"reason\": " + jsonString(result.reason);
    json += ", \"method\": " + jsonString(toString(odometry.method));
    json += ", \"iterations\": " + std::to_string(result.iterations);
    json += ", \"rms\": " + jsonNumber(result.rms, "%.6g");
    json += ", \"min_eigenvalue\": " + jsonNumber(result.min_eigenvalue, "%.6g");
    json += ", \"source_points\": " + std::to_string(source.cloud->size());
    json += ", \"target_points\": " + std::to_string(target.cloud->size());
    const Verification& check = result.verification;
    json += ", \"verified\": " + std::string(check.verified ? "true" : "false");
    json += ", \"overlap\": " + jsonNumber(check.overlap, "%.4f");
    json += ", \"free_space\": " + (check.free_space < 0.0 ? std::string("null") : jsonNumber(check.free_space, "%.4f"));
    json += ", \"visible_points\": " + std::to_string(check.visible_points);
    json += ", \"residual\": " + jsonNumber(check.residual, "%.6g");
    json += ", \"hypotheses\": " + std::to_string(check.hypotheses);
    json += ", \"runner_up_score\": " + jsonNumber(check.runner_up_score, "%.4f");
    json += ", \"verification_reason\": " + jsonString(check.reason);
    if (uses_features)
    {
      json += ", \"source_keypoints\": " + std::to_string(source.features->keypoints.size());
      json += ", \"target_keypoints\": " + std::to_string(target.features->keypoints.size());
      json += ", \"fbr_converged\": " + std::string(fbr.converged ? "true" : "false");
      json += ", \"fbr_inliers\": " + std::to_string(fbr.inliers);
      json += ", \"fbr_reason\": " + jsonString(fbr.reason);
    }
    json += "}\n";
    std::fputs(json.c_str(), stdout);
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "register_pair: %s\n", error.what());
    return 1;
  }
}
