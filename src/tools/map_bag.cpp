// Maps a recorded bag offline with the nodelets' core (MappingPipeline), as fast as the machine
// allows rather than at playback speed, and writes the map, the trajectory and per-frame timing.
//
// Input: depth images (16UC1 mm or 32FC1 m), camera_info from the depth or the rgb camera (the
// latest one seen is used; the camera drivers publish them side by side), and optionally color
// (--use-color, or depth_to_cloud/use_color in --config). Defaults fit both the TUM RGB-D bags and
// the output of tum_to_bag and simulate_bag.
//
// Output, each written as NAME.tmp and renamed, so a reader never sees half a file:
//   DIR/map.pcd         the voxel map, binary PCD, PointXYZRGB in the map frame
//   DIR/trajectory.txt  TUM format: depth image stamp and camera pose, one line per tracked frame,
//                       corrected by loop closure (each frame by the keyframe it was tracked against);
//                       one segment, which never restarts: frames after a loss of tracking that no
//                       loop placed, and a second pass after time went back, go to
//   DIR/trajectory_segments/NN.txt  one TUM file per other segment (01, 02, ...), each in the frame
//                       its odometry guessed; the folder is absent when there are none
//   DIR/stats.csv       stamp,time_ms,inliers,fitness,converged,map_points for every frame
//   DIR/summary.json    counts, timing statistics, per-stage medians, loops closed, and the ATE
//                       when the bag carries ground truth (simulate_bag, tum_to_bag) or --groundtruth
// Frames, as the live chain's map accumulator writes them (map_cloud, ~save_map, ~save_trajectory):
// the map frame is REP-105 `map` (x forward, y left, z up), the base_link's pose at the first frame;
// the trajectory holds the poses of the depth images' optical frame (z forward, x right, y down) in
// it, so its first pose is the mount base_link -> optical frame, not the identity. The mount is the
// bag's /tf_static chain from base_link to the depth images' frame when it has one, else
// --base-to-camera "x y z yaw pitch roll" (camera_link in base_link, default 0 0 0 0 0 0: the
// camera is the base) composed with camera_link -> optical frame as camera_frames.launch.xml
// publishes it (the optical rotation; 0 -0.045 0 m for camera_rgb_optical_frame, 0 -0.02 0 m for
// camera_depth_optical_frame). The pipeline maps in the first camera frame; its map and poses are
// moved by the mount on writing, a rigid motion that leaves the ATE as it is.
#include <cstdio>
#include <exception>
#include <string>

#include <kinect_mapping/trajectory.h>

#include "command_line.h"
#include "map_bag/bag_mapper.h"
#include "map_bag/interruption.h"
#include "map_bag/options.h"
#include "map_bag/outputs.h"
#include "map_bag/settings.h"
#include "map_bag/statistics.h"

using namespace kinect_mapping;
using namespace kinect_mapping::map_bag;

namespace
{
constexpr int kExitLostTrack = 3;

// What to try when most frames were lost: the motion between frames is beyond the odometry's reach
// (hand-held data, a low frame rate), or the frames hold nothing it can track (depth in other units).
std::string lostTrackAdvice(const Options& options, const Settings& settings, const Summary& summary)
{
  std::string advice = "map_bag: only " + std::to_string(summary.tracked) + " of " + std::to_string(summary.frames) +
                       " frames tracked (method " + toString(settings.pipeline.odometry.method) + ")";
  if (summary.skipped > 0)
    advice += ", " + std::to_string(summary.skipped) + " skipped before registration";
  advice += ". What helps:\n";
  if (settings.pipeline.odometry.method != RegistrationMethod::FbrIcp)
    advice += "  --method fbr_icp    feature matching gives ICP its start when the camera moves far between frames\n";
  if (options.config.find("handheld.yaml") == std::string::npos)
    advice += "  --config $(rospack find kinect_mapping)/config/handheld.yaml\n"
              "                      the settings for hand-held data with steps of decimetres and tens of degrees\n";
  if (summary.skipped > 0 || summary.tracked == 0)
    advice += "  check the depth's units: frames skipped or never tracked often mean a wrong depth scale\n"
              "  (tum_to_bag --depth-scale: 1000 for millimetres, 5000 for TUM's unit)\n";
  return advice;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("map_bag", argc, argv, parseOptions, &options)) return 2;
  try
  {
    const Settings settings = loadSettings(options);
    BagMapper mapper(options, settings);
    mapper.open();
    makeDirectories(options.output);
    installInterruptHandler();
    const RunResult run = mapper.run();
    const Summary summary = summarize(run);
    const Accuracy accuracy = evaluate(run);
    if (!accuracy.problem.empty())
      std::fprintf(stderr, "map_bag: warning: no ATE against %s: %s\n", run.groundtruth_source.c_str(),
                   accuracy.problem.c_str());
    const VoxelMap& map = mapper.pipeline().map();

    const std::string dir = options.output + "/";
    writeAtomically(dir + "map.pcd", [&](const std::string& path) { writeMap(path, map, run.T_map_first_camera); });
    writeAtomically(dir + "trajectory.txt",
                    [&](const std::string& path) { writeTumTrajectory(path, run.trajectory); });
    writeSegments(dir + "trajectory_segments", run.other_segments);
    writeAtomically(dir + "stats.csv", [&](const std::string& path) { writeText(path, statsCsv(run.frames)); });
    writeAtomically(dir + "summary.json", [&](const std::string& path) {
      writeText(path, summaryJson(options, settings, run, summary, map, accuracy));
    });

    std::printf("map_bag: %zu frames%s, %zu tracked (%zu lost), %.1f fps, %.1f ms/frame median, map %zu points\n"
                "map_bag: wrote %smap.pcd, trajectory.txt, stats.csv, summary.json\n",
                summary.frames, run.interrupted ? " (interrupted)" : "", summary.tracked,
                summary.frames - summary.tracked, summary.fps, summary.ms_median, map.size(), dir.c_str());
    if (settings.pipeline.loop_closure.enabled)
      std::printf("map_bag: loop closure: %zu loops closed, %zu candidates checked (%.1f ms each, mean), "
                  "%.1f ms per optimization (mean)\n",
                  run.loops.loops_closed, run.loops.check_ms.size(), mean(run.loops.check_ms),
                  mean(run.loops.optimize_ms));
    else
      std::printf("map_bag: loop closure: off (--no-loop-closure)\n");
    if (accuracy.available)
      std::printf("map_bag: ATE rmse %.4f m, max %.4f m over %zu frames (odometry alone: rmse %.4f m)\n",
                  accuracy.ate_rmse, accuracy.ate_max, accuracy.matches, accuracy.odometry_ate_rmse);
    if (run.interrupted) return 130;
    if (2 * summary.tracked < summary.frames)
    {
      std::fflush(stdout);
      std::fputs(lostTrackAdvice(options, settings, summary).c_str(), stderr);
      return kExitLostTrack;
    }
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "map_bag: %s\n", error.what());
    return 1;
  }
}
