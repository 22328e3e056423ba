// The simulated Kinect beside a real one: writes what nodes/plot_sensor_model draws as
// sensor_model.png (make demo).
//
// Written to --output DIR:
//   sensor_model_sim_depth.pgm   a simulated depth frame (16-bit mm) of the scripted loop
//   sensor_model_real_depth.pgm  the real Kinect v1 depth frame it is shown beside, when found
//   sensor_model_residuals.csv   source,distance_m,residual_mm: each point's distance from the
//                                plane fitted to its patch
//   sensor_model_summary.csv     one row per patch: where it is, its depth, the residual RMS, the
//                                simulator's model at that depth, and the residual's correlation
//                                between pixels 1, 2 and 4 apart along the rows (u) and the columns (v)
// Simulated patches: a wall facing the camera at 1, 2 and 3 m, the central 96x96 pixels (its 25
// pieces of 32x32 pixels on a 16 px grid are the candidates). Real patches (source "real": the
// five slambook2 ch5_rgbd frames; "real_tum": the three TUM RGB-D frames of the data folder): of
// every 32x32 patch (on a 16 px grid) with depth everywhere and a median within 0.25 m of 1, 2
// and 3 m, the flattest (the smallest residual RMS about its plane: a piece of wall or floor rather
// than of furniture); the summary also gives the median RMS of all those candidates, and the
// residual's correlation averaged over the flattest quarter of them (one patch's is a noisy
// estimate).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: sensor_model_report --output DIR [options]\n"
    "\n"
    "Measures the simulated Kinect's depth noise against a real Kinect v1's: residuals about planes\n"
    "fitted at 1, 2 and 3 m (simulated walls; the flattest real patches at those depths), and one\n"
    "depth frame of each, as CSV and PGM files for nodes/plot_sensor_model.\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Without the real frames (DATA/slambook2/ch5_rgbd/depth/N.pgm) only the simulated half is\n"
    "written, with a message. Exit status: 0 success, 1 failure, 2 bad command line.\n";

constexpr double kDistances[] = {1.0, 2.0, 3.0};
constexpr int kRealPatch = 32;
constexpr int kSimPatch = 96;
constexpr int kCorrelationLags[] = {1, 2, 4};

struct Options
{
  std::string output;
  std::string data = "../shared/data";
  NoiseModel noise_model = NoiseModel::kinect;
  long seed = 1;
};

// One patch's points: where they are (camera frame, m) and their pixels within the patch.
struct PatchPoints
{
  int size = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<int> pixels;  // v * size + u
};

// One patch's points and their distances from the fitted plane; the residual's correlation
// between pixels kCorrelationLags apart along the rows (u) and the columns (v).
struct PlaneFit
{
  double rms = std::numeric_limits<double>::infinity();
  double median_depth = 0.0;
  std::vector<double> residuals;
  double correlation_u[std::size(kCorrelationLags)] = {};
  double correlation_v[std::size(kCorrelationLags)] = {};
};

// Correlation of the residuals (mean removed) of pixel pairs `du`, `dv` apart that both have one.
double residualCorrelation(const PatchPoints& patch, const std::vector<double>& residuals, int du, int dv)
{
  std::vector<double> grid(static_cast<size_t>(patch.size) * patch.size, std::numeric_limits<double>::quiet_NaN());
  double mean = 0.0;
  for (size_t i = 0; i < residuals.size(); ++i) mean += residuals[i];
  mean /= static_cast<double>(residuals.size());
  double variance = 0.0;
  for (size_t i = 0; i < residuals.size(); ++i)
  {
    grid[patch.pixels[i]] = residuals[i] - mean;
    variance += (residuals[i] - mean) * (residuals[i] - mean);
  }
  variance /= static_cast<double>(residuals.size());
  double sum = 0.0;
  size_t pairs = 0;
  for (int v = 0; v + dv < patch.size; ++v)
    for (int u = 0; u + du < patch.size; ++u)
    {
      const double a = grid[static_cast<size_t>(v) * patch.size + u];
      const double b = grid[static_cast<size_t>(v + dv) * patch.size + u + du];
      if (std::isnan(a) || std::isnan(b)) continue;
      sum += a * b;
      ++pairs;
    }
  return pairs > 0 && variance > 0.0 ? sum / pairs / variance : 0.0;
}

PlaneFit fitPlane(const PatchPoints& patch)
{
  const std::vector<Eigen::Vector3d>& points = patch.points;
  PlaneFit fit;
  if (points.size() < 10)
    return fit;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points)
    mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points)
    scatter += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  const Eigen::Vector3d normal = solver.eigenvectors().col(0);
  double sum = 0.0;
  std::vector<double> depths;
  for (const auto& p : points)
  {
    fit.residuals.push_back(normal.dot(p - mean));
    sum += fit.residuals.back() * fit.residuals.back();
    depths.push_back(p.z());
  }
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  fit.median_depth = depths[depths.size() / 2];
  fit.rms = std::sqrt(sum / static_cast<double>(points.size()));
  for (size_t k = 0; k < std::size(kCorrelationLags); ++k)
  {
    fit.correlation_u[k] = residualCorrelation(patch, fit.residuals, kCorrelationLags[k], 0);
    fit.correlation_v[k] = residualCorrelation(patch, fit.residuals, 0, kCorrelationLags[k]);
  }
  return fit;
}

// The points of the depth patch at (u0, v0), size x size; empty when a pixel has no depth and
// `complete` is asked for.
PatchPoints patchPoints(const uint16_t* depth, double metres_per_unit, int width, const CameraIntrinsics& intrinsics,
                        int u0, int v0, int size, bool complete)
{
  PatchPoints patch;
  patch.size = size;
  for (int v = v0; v < v0 + size; ++v)
    for (int u = u0; u < u0 + size; ++u)
    {
      const double z = depth[static_cast<size_t>(v) * width + u] * metres_per_unit;
      if (!(z > 0.0))
      {
        if (complete)
          return {};
        continue;
      }
      patch.points.emplace_back((u - intrinsics.cx) / intrinsics.fx * z, (v - intrinsics.cy) / intrinsics.fy * z, z);
      patch.pixels.push_back((v - v0) * size + (u - u0));
    }
  return patch;
}

struct Row
{
  std::string source;
  double distance;
  std::string patch;
  PlaneFit fit;
  // Every candidate patch's fit: how typical the chosen one is.
  std::vector<PlaneFit> candidates;
};

void writeDepth(const std::string& path, int width, int height, const uint16_t* depth)
{
  Image16 image(width, height);
  std::copy(depth, depth + static_cast<size_t>(width) * height, image.data.begin());
  writeImage(path, image);
}

// The simulator: walls facing the camera at each distance.
std::vector<Row> simulatedRows(const SimulatedCameraSettings& camera)
{
  std::vector<Row> rows;
  for (const double distance : kDistances)
  {
    SimulatedScene wall;
    SceneBox box;
    box.center = Eigen::Vector3d(distance + 0.05, 0.0, 0.0);
    box.half_extents = Eigen::Vector3d(0.05, 10.0, 10.0);
    box.look.pattern = SurfacePattern::kPlain;
    wall.boxes.push_back(box);
    Isometry facing = Isometry::Identity();
    facing.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const RenderedFrame frame = renderFrame(wall, facing, camera, 1);
    const int u0 = (frame.width - kSimPatch) / 2, v0 = (frame.height - kSimPatch) / 2;
    char patch[96];
    std::snprintf(patch, sizeof(patch), "wall, pixels %d-%d x %d-%d", u0, u0 + kSimPatch - 1, v0, v0 + kSimPatch - 1);
    rows.push_back({"simulated", distance, patch,
                    fitPlane(patchPoints(frame.depth_mm.data(), 0.001, frame.width, camera.intrinsics, u0, v0,
                                         kSimPatch, false)),
                    {}});
    // Its 32x32 pieces, on the real patches' grid, as the candidates: their correlation is measured
    // over the same size of plane as the real one (a larger plane's fit takes less of it away).
    for (int v = v0; v + kRealPatch <= v0 + kSimPatch; v += kRealPatch / 2)
      for (int u = u0; u + kRealPatch <= u0 + kSimPatch; u += kRealPatch / 2)
        rows.back().candidates.push_back(
            fitPlane(patchPoints(frame.depth_mm.data(), 0.001, frame.width, camera.intrinsics, u, v, kRealPatch, false)));
  }
  return rows;
}

// Real Kinect v1 depth frames of one source (the summary's source column): each file with its
// camera, and the depth unit.
struct RealSource
{
  struct Frame
  {
    std::string path;
    CameraIntrinsics intrinsics;
  };
  std::string source;
  double metres_per_unit;
  std::vector<Frame> frames;
};

// slambook2's five ch5 rgbd frames (millimetres; the intrinsics of its README), drawn beside the
// simulated frame; and the TUM RGB-D frames (1/5000 m; the fr2 pair's K, TUM's nominal one for the
// single frame), measured alongside.
std::vector<RealSource> realSources(const std::string& data)
{
  RealSource slambook{"real", 0.001, {}};
  for (int n = 1; n <= 5; ++n)
    slambook.frames.push_back(
        {data + "/slambook2/ch5_rgbd/depth/" + std::to_string(n) + ".pgm", {640, 480, 518.0, 519.0, 325.5, 253.5}});
  const CameraIntrinsics fr2{640, 480, 520.9, 521.0, 325.1, 249.7};
  const RealSource tum{"real_tum",
                       0.0002,
                       {{data + "/slambook2/ch7_tum_fr2_pair/1_depth.png", fr2},
                        {data + "/slambook2/ch7_tum_fr2_pair/2_depth.png", fr2},
                        {data + "/tum_single/TUM_depth.png", {640, 480, 525.0, 525.0, 319.5, 239.5}}}};
  return {slambook, tum};
}

// The flattest complete patch near each distance over the frames of `source` that are found.
std::vector<Row> realRows(const RealSource& source, std::vector<std::string>* frames_read)
{
  std::vector<Row> best(std::size(kDistances));
  for (size_t k = 0; k < best.size(); ++k)
    best[k] = {source.source, kDistances[k], "", PlaneFit(), {}};
  for (const RealSource::Frame& frame : source.frames)
  {
    const std::string& path = frame.path;
    if (!std::filesystem::exists(path))
      continue;
    const Image16 depth = readDepthImage(path);
    const CameraIntrinsics& intrinsics = frame.intrinsics;
    frames_read->push_back(path);
    for (int v0 = 0; v0 + kRealPatch <= depth.height; v0 += kRealPatch / 2)
      for (int u0 = 0; u0 + kRealPatch <= depth.width; u0 += kRealPatch / 2)
      {
        const PatchPoints patch =
            patchPoints(depth.data.data(), source.metres_per_unit, depth.width, intrinsics, u0, v0, kRealPatch, true);
        if (patch.points.empty())
          continue;
        PlaneFit fit = fitPlane(patch);
        for (size_t k = 0; k < best.size(); ++k)
          if (std::abs(fit.median_depth - kDistances[k]) < 0.25)
            best[k].candidates.push_back(fit);
        for (size_t k = 0; k < best.size(); ++k)
          if (std::abs(fit.median_depth - kDistances[k]) < 0.25 && fit.rms < best[k].fit.rms)
          {
            char patch[96];
            std::snprintf(patch, sizeof(patch), "%s, pixels %d-%d x %d-%d",
                          std::filesystem::path(path).filename().c_str(), u0, u0 + kRealPatch - 1, v0,
                          v0 + kRealPatch - 1);
            best[k].patch = patch;
            best[k].fit = fit;
          }
      }
  }
  std::vector<Row> rows;
  for (Row& row : best)
    if (!row.patch.empty())
      rows.push_back(std::move(row));
  return rows;
}

// The command line; a UsageError says what is wrong with it.
Options parseOptions(int argc, char** argv)
{
  Options parsed;
  CommandLine(kUsage,
              {Flag::text("--output", "DIR", "folder to write into (required; created)", &parsed.output),
               Flag::text("--data", "DIR", "the real sensor data (default ../shared/data)", &parsed.data),
               Flag::custom("--noise-model", "M", "simulated sensor model: kinect (default), basic or ideal",
                            [&parsed](const char* value) {
                              if (!parseNoiseModel(value, &parsed.noise_model))
                                throw UsageError(std::string("--noise-model must be ideal, basic or kinect, got '") +
                                                 value + "'");
                            }),
               Flag::integer("--seed", "N", "noise seed (default 1)", &parsed.seed, 0)},
              kEpilogue, 22)
      .parse(argc, argv);
  if (parsed.output.empty()) throw UsageError("--output DIR is required");
  return parsed;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("sensor_model_report", argc, argv, parseOptions, &options)) return 2;
  try
  {
    std::filesystem::create_directories(options.output);
    SimulatedCameraSettings camera;
    camera.noise_model = options.noise_model;
    camera.seed = static_cast<unsigned>(options.seed);

    const SimulatedScene room = makeIndoorRoom(camera.seed);
    const double t = 3.0;
    const RenderedFrame frame = renderFrame(
        room, [&camera, t](double offset) { return simulatedCameraPose(SimulatedPath::loop, t + offset, camera.noise_model); },
        camera, 90);
    writeDepth(options.output + "/sensor_model_sim_depth.pgm", frame.width, frame.height, frame.depth_mm.data());

    std::vector<Row> rows = simulatedRows(camera);
    const std::string real_folder = options.data + "/slambook2/ch5_rgbd/depth";
    // The first source's frames are the ones shown beside the simulated frame.
    std::vector<std::string> frames_read;
    std::vector<Row> real;
    for (const RealSource& source : realSources(options.data))
    {
      std::vector<std::string> read;
      const std::vector<Row> source_rows = realRows(source, &read);
      real.insert(real.end(), source_rows.begin(), source_rows.end());
      if (frames_read.empty()) frames_read = read;
    }
    const std::string real_copy = options.output + "/sensor_model_real_depth.pgm";
    std::filesystem::remove(real_copy);
    if (frames_read.empty())
      std::fprintf(stderr, "sensor_model_report: no real frames in %s: the real half is left out\n",
                   real_folder.c_str());
    else
      std::filesystem::copy_file(frames_read.front(), real_copy);
    rows.insert(rows.end(), real.begin(), real.end());

    std::ofstream residuals(options.output + "/sensor_model_residuals.csv");
    std::ofstream summary(options.output + "/sensor_model_summary.csv");
    residuals << "source,distance_m,residual_mm\n";
    summary << "source,distance_m,patch,median_depth_m,points,rms_mm,model_mm,candidates,candidates_median_rms_mm";
    for (const char axis : {'u', 'v'})
      for (const int lag : kCorrelationLags) summary << ",correlation_" << axis << "_" << lag << "px";
    summary << "\n";
    for (const Row& row : rows)
    {
      // The simulator's expectation at the patch's depth: axial noise and quantization.
      const double z = row.fit.median_depth;
      const double sigma = camera.noise_model == NoiseModel::kinect ? kinectAxialSigma(camera.kinect, z, 0.0)
                           : camera.noise_model == NoiseModel::basic ? kinectDepthSigma(z)
                                                                     : 0.0;
      const double quantum = camera.noise_model == NoiseModel::ideal ? 0.0 : kinectDepthQuantum(z);
      const double model = std::sqrt(sigma * sigma + quantum * quantum / 12.0);
      std::vector<PlaneFit> candidates = row.candidates;
      std::sort(candidates.begin(), candidates.end(),
                [](const PlaneFit& a, const PlaneFit& b) { return a.rms < b.rms; });
      // The flattest quarter's correlation: the others' residuals are partly the furniture's shape.
      const size_t flattest = std::max<size_t>(1, candidates.size() / 4);
      double correlation[2][std::size(kCorrelationLags)] = {};
      for (size_t i = 0; i < flattest; ++i)
        for (size_t k = 0; k < std::size(kCorrelationLags); ++k)
        {
          correlation[0][k] += candidates[i].correlation_u[k] / flattest;
          correlation[1][k] += candidates[i].correlation_v[k] / flattest;
        }
      char line[320];
      std::snprintf(line, sizeof(line), "%s,%.1f,\"%s\",%.3f,%zu,%.2f,%.2f,%zu,%.2f", row.source.c_str(),
                    row.distance, row.patch.c_str(), z, row.fit.residuals.size(), 1000 * row.fit.rms, 1000 * model,
                    candidates.size(), 1000 * candidates[candidates.size() / 2].rms);
      std::string text = line;
      for (const auto& axis : correlation)
        for (const double value : axis)
        {
          std::snprintf(line, sizeof(line), ",%.2f", value);
          text += line;
        }
      text += "\n";
      summary << text;
      std::printf("%s", text.c_str());
      for (const double r : row.fit.residuals)
      {
        std::snprintf(line, sizeof(line), "%s,%.1f,%.2f\n", row.source.c_str(), row.distance, 1000 * r);
        residuals << line;
      }
    }
    if (!residuals || !summary) throw std::runtime_error(options.output + ": cannot write the CSV files");
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "sensor_model_report: %s\n", error.what());
    return 1;
  }
  return 0;
}
