#include "odometry_path.h"

#include <algorithm>
#include <ctime>
#include <functional>
#include <stdexcept>

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
namespace
{
double processCpuMs()
{
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}
}  // namespace

OdometryStageTimes odometryPath(SimulatedFrames& sim, int frames, const PipelineSettings& settings)
{
  OdometryStageTimes t;
  MappingPipeline pipeline{settings};
  const Isometry first = SimulatedFrames::pose(0);
  for (int i = 0; i < frames; ++i)
  {
    renderFrame(sim.scene, SimulatedFrames::pose(i), sim.camera, static_cast<unsigned>(i), &sim.frame);
    const DepthImageView view{reinterpret_cast<const uint8_t*>(sim.frame.depth_mm.data()), sim.frame.width,
                              sim.frame.height, 2 * sim.frame.width, DepthEncoding::Millimetres16};
    const double cpu_start = processCpuMs();
    const PipelineFrameResult result = pipeline.process(view, sim.camera.intrinsics, nullptr, 1.0 + i / 30.0);
    t.cpu.push_back(processCpuMs() - cpu_start);
    if (result.skipped) throw std::runtime_error("simulated frame " + std::to_string(i) + ": " + result.reason);
    ++t.frames;
    t.depth_to_cloud.push_back(result.times.depth_to_cloud);
    t.downsample.push_back(result.times.downsample);
    t.registration.push_back(result.times.registration);
    t.odometry_path.push_back(result.times.depth_to_cloud + result.times.downsample + result.times.registration);
    t.total.push_back(result.times.total);
    if (result.odometry.keyframe)
    {
      ++t.keyframes;
      if (i > 0) t.keyframe_registration.push_back(result.times.registration);
    }
    if (!result.odometry.tracked) ++t.lost;
    const Isometry truth = first.inverse() * SimulatedFrames::pose(i);
    if (i > 0)
      t.path_length_m += (SimulatedFrames::pose(i).translation() - SimulatedFrames::pose(i - 1).translation()).norm();
    t.error_m.push_back(translationError(result.odometry.T_odom_camera, truth));
    t.error_deg.push_back(rotationErrorDeg(result.odometry.T_odom_camera, truth));
  }
  t.map_points = pipeline.map().size();
  return t;
}

std::vector<OdometryConfiguration> odometryConfigurations()
{
  OdometryConfiguration defaults{"defaults (pixel_stride 2)", PipelineSettings()};
  OdometryConfiguration every_pixel{"downsample/pixel_stride 1", PipelineSettings()};
  every_pixel.settings.downsample.pixel_stride = 1;
  return {defaults, every_pixel};
}

void stageTable(std::ostringstream& md, const std::vector<OdometryConfiguration>& configurations,
                const std::vector<OdometryStageTimes>& times, int frames)
{
  md << "\n## Per-frame odometry path (640x480 simulated frames)\n\n"
     << frames << " frames of the scripted loop (noise on), the first " << format("%.0f", frames / 30.0)
     << " s, through the mapping pipeline, as map_bag and the nodelets run it (2 threads). Rendering is not "
        "timed. Each cell: median / p90 ms per frame, wall clock; the CPU row is the process's CPU time per frame "
        "over both threads, which other processes on the machine inflate much less than the wall clock. Drift: "
        "the odometry's position error against ground truth (no alignment, no loop closure) over the distance "
        "travelled.\n\n";
  md << "| stage |";
  for (const OdometryConfiguration& c : configurations) md << " " << c.name << " |";
  md << "\n|---|";
  for (size_t i = 0; i < configurations.size(); ++i) md << "---:|";
  md << "\n";
  const auto row = [&](const char* name, std::vector<double> OdometryStageTimes::*field) {
    md << "| " << name << " |";
    for (const OdometryStageTimes& t : times)
    {
      const std::vector<double>& v = t.*field;
      md << " " << (v.empty() ? std::string("–") : format("%.2f", median(v)) + " / " + format("%.2f", percentile(v, 0.9)))
         << " |";
    }
    md << "\n";
  };
  row("depth_to_cloud", &OdometryStageTimes::depth_to_cloud);
  row("downsample (image-grid normals + voxel grid 1 cm, one pass)", &OdometryStageTimes::downsample);
  row("registration (ICP against the keyframe)", &OdometryStageTimes::registration);
  row("**odometry path** (the three above)", &OdometryStageTimes::odometry_path);
  row("pipeline total (with map insertion on keyframes)", &OdometryStageTimes::total);
  row("CPU time per frame, both threads", &OdometryStageTimes::cpu);
  row("frames that became keyframes: registration + target preparation", &OdometryStageTimes::keyframe_registration);
  const auto line = [&](const char* name, const std::function<std::string(const OdometryStageTimes&)>& cell) {
    md << "| " << name << " |";
    for (const OdometryStageTimes& t : times) md << " " << cell(t) << " |";
    md << "\n";
  };
  line("keyframes / frames lost", [](const OdometryStageTimes& t) {
    return std::to_string(t.keyframes) + " / " + std::to_string(t.lost);
  });
  line("pose error median / max (mm, deg)", [](const OdometryStageTimes& t) {
    return format("%.1f", median(t.error_m) * 1e3) + " / " +
           format("%.1f", *std::max_element(t.error_m.begin(), t.error_m.end()) * 1e3) + " mm, " +
           format("%.2f", median(t.error_deg)) + " / " +
           format("%.2f", *std::max_element(t.error_deg.begin(), t.error_deg.end())) + "°";
  });
  line("drift: final / max error over the path", [](const OdometryStageTimes& t) {
    const double path = std::max(1e-9, t.path_length_m);
    return format("%.2f", 100.0 * t.error_m.back() / path) + " % / " +
           format("%.2f", 100.0 * *std::max_element(t.error_m.begin(), t.error_m.end()) / path) + " % of " +
           format("%.2f", path) + " m";
  });
  line("map points at the end", [](const OdometryStageTimes& t) { return std::to_string(t.map_points); });
}
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
