#pragma once
// The files map_bag writes: the map, stats.csv and summary.json, each replaced at once.
#include <functional>
#include <string>
#include <vector>

#include <kinect_mapping/pipeline.h>

#include "options.h"
#include "run_result.h"
#include "settings.h"
#include "statistics.h"

namespace kinect_mapping
{
namespace map_bag
{
/// Creates `path` and its parents where missing; throws when it is not a directory.
void makeDirectories(const std::string& path);

// Writes through `write(temporary_path)`, then renames: readers see the old file or the new one.
void writeAtomically(const std::string& path, const std::function<void(const std::string&)>& write);

/// `text` into `path`; throws when the write fails.
void writeText(const std::string& path, const std::string& text);

/// The voxel map as binary PCD, moved into the map frame.
void writeMap(const std::string& path, const VoxelMap& map, const Isometry& T_map_first_camera);

/// The other trajectory segments as `dir`/01.txt, 02.txt, ... (TUM), replacing those of an
/// earlier run; `dir` is removed when there are none and it holds nothing else.
void writeSegments(const std::string& dir, const std::vector<Trajectory>& segments);

/// stamp,time_ms,inliers,fitness,converged,map_points, one line a frame.
std::string statsCsv(const std::vector<FrameStats>& frames);

/// summary.json's text.
std::string summaryJson(const Options& options, const Settings& settings, const RunResult& run,
                        const Summary& summary, const VoxelMap& map, const Accuracy& accuracy);
}  // namespace map_bag
}  // namespace kinect_mapping
