#include "outputs.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <sys/stat.h>

#include <pcl/common/transforms.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/map_io.h>

#include "../json_text.h"

namespace kinect_mapping
{
namespace map_bag
{
void writeSegments(const std::string& dir, const std::vector<Trajectory>& segments)
{
  const SaveResult saved = saveTrajectorySegments(segments, dir);
  if (!saved.success) throw std::runtime_error(saved.message);
}

void makeDirectories(const std::string& path)
{
  for (size_t slash = path.find('/', 1);; slash = path.find('/', slash + 1))
  {
    const std::string prefix = path.substr(0, slash);
    if (!prefix.empty() && ::mkdir(prefix.c_str(), 0777) != 0 && errno != EEXIST)
      throw std::runtime_error(prefix + ": cannot create directory: " + std::strerror(errno));
    if (slash == std::string::npos) break;
  }
  struct stat info;
  if (::stat(path.c_str(), &info) != 0 || !S_ISDIR(info.st_mode))
    throw std::runtime_error(path + ": not a directory");
}

// Writes through `write(temporary_path)`, then renames: readers see the old file or the new one.
void writeAtomically(const std::string& path, const std::function<void(const std::string&)>& write)
{
  const std::string temporary = path + ".tmp";
  try
  {
    write(temporary);
    if (std::rename(temporary.c_str(), path.c_str()) != 0)
      throw std::runtime_error(path + ": cannot rename " + temporary + ": " + std::strerror(errno));
  }
  catch (...)
  {
    std::remove(temporary.c_str());
    throw;
  }
}

void writeText(const std::string& path, const std::string& text)
{
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
}

void writeMap(const std::string& path, const VoxelMap& map, const Isometry& T_map_first_camera)
{
  const Cloud::Ptr cloud = map.toCloud();
  pcl::transformPointCloud(*cloud, *cloud, T_map_first_camera.matrix().cast<float>());
  if (cloud->empty())
  {
    // PCL refuses to write an empty cloud; a header with zero points is still a valid PCD.
    writeText(path, pcl::PCDWriter::generateHeader<Point>(*cloud, 0) + "DATA binary\n");
    return;
  }
  if (pcl::io::savePCDFileBinary(path, *cloud) != 0) throw std::runtime_error(path + ": cannot write the map");
}

std::string statsCsv(const std::vector<FrameStats>& frames)
{
  std::string csv = "stamp,time_ms,inliers,fitness,converged,map_points\n";
  char line[160];
  for (const FrameStats& frame : frames)
  {
    std::snprintf(line, sizeof(line), "%.6f,%.3f,%d,%.4f,%d,%zu\n", frame.stamp, frame.times.total, frame.inliers,
                  frame.fitness, frame.converged ? 1 : 0, frame.map_points);
    csv += line;
  }
  return csv;
}

std::string summaryJson(const Options& options, const Settings& settings, const RunResult& run,
                        const Summary& summary, const VoxelMap& map, const Accuracy& accuracy)
{
  // Stage medians over the frames that ran the whole chain; a skipped frame stops early.
  std::map<std::string, std::vector<double>> stages;
  for (const FrameStats& frame : run.frames)
  {
    if (frame.skipped) continue;
    stages["depth_to_cloud"].push_back(frame.times.depth_to_cloud);
    stages["downsample"].push_back(frame.times.downsample);
    stages["features"].push_back(frame.times.features);
    stages["registration"].push_back(frame.times.registration);
    stages["map"].push_back(frame.times.map);
  }
  std::ostringstream json;
  json.precision(6);
  json << "{\n"
       << "  \"bag\": " << jsonString(options.bag) << ",\n"
       << "  \"depth_topic\": " << jsonString(run.depth_topic) << ",\n"
       << "  \"camera_frame\": " << jsonString(run.camera_frame) << ",\n"
       << "  \"mount_source\": " << jsonString(run.mount_source) << ",\n"
       << "  \"use_color\": " << (settings.use_color ? "true" : "false") << ",\n"
       << "  \"depth_correction\": " << jsonString(settings.pipeline.depth_to_cloud.depth_correction) << ",\n"
       << "  \"method\": " << jsonString(toString(settings.pipeline.odometry.method)) << ",\n"
       << "  \"frames\": " << summary.frames << ",\n"
       << "  \"frames_in_bag\": " << run.total << ",\n"
       << "  \"tracked\": " << summary.tracked << ",\n"
       << "  \"failures\": " << summary.frames - summary.tracked << ",\n"
       << "  \"skipped\": " << summary.skipped << ",\n"
       << "  \"interrupted\": " << (run.interrupted ? "true" : "false") << ",\n"
       << "  \"wall_seconds\": " << run.wall_seconds << ",\n"
       << "  \"fps\": " << summary.fps << ",\n"
       << "  \"ms_per_frame_mean\": " << summary.ms_mean << ",\n"
       << "  \"ms_per_frame_median\": " << summary.ms_median << ",\n"
       << "  \"ms_per_frame_max\": " << summary.ms_max << ",\n"
       << "  \"stage_ms_median\": {";
  const char* const kStages[] = {"depth_to_cloud", "downsample", "features", "registration", "map"};
  for (size_t i = 0; i < 5; ++i)
    json << (i ? ", " : "") << "\"" << kStages[i] << "\": " << median(stages[kStages[i]]);
  json << "},\n"
       << "  \"map_points\": " << map.size() << ",\n"
       << "  \"map_bytes\": " << map.bytes() << ",\n"
       << "  \"keyframes\": " << map.keyframes().size() << ",\n";
  if (!run.memory.empty())
  {
    const MemorySample& last = run.memory.back();
    json << "  \"graph_keyframes\": " << last.graph_keyframes << ",\n"
         << "  \"revisits\": " << last.graph_keyframes - last.map_keyframes << ",\n"
         << "  \"graph_nodes\": " << last.graph_nodes << ",\n"
         << "  \"graph_edges\": " << last.graph_edges << ",\n"
         << "  \"loop_closure_bytes\": " << last.loop_closure_bytes << ",\n"
         << "  \"memory\": [";
    for (size_t i = 0; i < run.memory.size(); ++i)
    {
      const MemorySample& m = run.memory[i];
      json << (i ? ",\n    " : "\n    ") << "{\"seconds\": " << m.seconds << ", \"frames\": " << m.frames
           << ", \"map_points\": " << m.map_points << ", \"map_bytes\": " << m.map_bytes
           << ", \"map_keyframes\": " << m.map_keyframes << ", \"graph_keyframes\": " << m.graph_keyframes
           << ", \"graph_nodes\": " << m.graph_nodes << ", \"graph_edges\": " << m.graph_edges
           << ", \"loop_closure_bytes\": " << m.loop_closure_bytes << ", \"resident_bytes\": " << m.resident_bytes
           << "}";
    }
    json << "\n  ],\n";
  }
  const LoopStats& loops = run.loops;
  json << "  \"segments\": " << (run.trajectory.empty() ? 0 : 1) + run.other_segments.size() << ",\n"
       << "  \"loop_closure\": " << (settings.pipeline.loop_closure.enabled ? "true" : "false") << ",\n"
       << "  \"loops_closed\": " << loops.loops_closed << ",\n"
       << "  \"loop_checks\": " << loops.check_ms.size() << ",\n"
       << "  \"loop_check_ms_mean\": " << mean(loops.check_ms) << ",\n"
       << "  \"loop_check_ms_max\": " << maximum(loops.check_ms) << ",\n"
       << "  \"loop_keyframe_ms_mean\": " << mean(loops.keyframe_ms) << ",\n"
       << "  \"loop_optimize_ms_mean\": " << mean(loops.optimize_ms) << ",\n"
       << "  \"loop_optimize_ms_max\": " << maximum(loops.optimize_ms) << ",\n"
       << "  \"map_rebuilds\": " << loops.rebuild_ms.size() << ",\n"
       << "  \"map_rebuild_ms_max\": " << maximum(loops.rebuild_ms);
  if (accuracy.available)
    json << ",\n  \"groundtruth\": " << jsonString(run.groundtruth_source) << ",\n"
         << "  \"ate_matches\": " << accuracy.matches << ",\n"
         << "  \"ate_rmse\": " << accuracy.ate_rmse << ",\n"
         << "  \"ate_max\": " << accuracy.ate_max << ",\n"
         << "  \"ate_odometry_rmse\": " << accuracy.odometry_ate_rmse;
  json << "\n}\n";
  return json.str();
}
}  // namespace map_bag
}  // namespace kinect_mapping
