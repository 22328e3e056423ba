#include "sequence_section.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/trajectory.h>

#include "methods.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
namespace
{
struct SequenceResult
{
  int frames = 0;
  int tracked = 0;
  int keyframes = 0;
  double ate_rmse = std::nan("");
  double ate_max = std::nan("");
  double ms_per_frame = 0.0;
  std::string first_loss;
};

SequenceResult runSequence(SimulatedFrames& sim, RegistrationMethod method, bool recover, int step, int frames)
{
  OdometrySettings settings;
  settings.method = method;
  settings.recover_with_fbr = recover;
  settings.fbr.voxel_size = kMainVoxel;
  FeatureSettings features;
  features.voxel_size = kMainVoxel;
  settings.features = features;
  Odometry odometry(settings);
  Trajectory truth, estimate;
  SequenceResult result;
  double total_ms = 0.0;
  for (int k = 0; k < frames; ++k)
  {
    const int index = k * step;
    const Cloud::Ptr organized = sim.cloud(index);
    const auto start = Clock::now();
    DownsampleSettings down;
    down.voxel_size = kMainVoxel;
    OdometryFrame frame;
    frame.stamp = 1.0 + index / 30.0;  // 0 is no stamp
    frame.cloud = downsampleWithNormals(*organized, OrganizedNormalSettings(), down);
    if (method != RegistrationMethod::Icp)
      frame.features = std::make_shared<FeatureSet>(computeFeatures(*frame.cloud, features));
    const OdometryUpdate update = odometry.track(frame);
    total_ms += millisecondsSince(start);
    ++result.frames;
    result.tracked += update.tracked ? 1 : 0;
    result.keyframes += update.keyframe ? 1 : 0;
    if (!update.tracked && result.first_loss.empty())
      result.first_loss = "frame " + std::to_string(index) + ": " + update.reason;
    truth.push_back({frame.stamp, SimulatedFrames::pose(index)});
    estimate.push_back({frame.stamp, update.T_odom_camera});
  }
  result.ms_per_frame = total_ms / std::max(1, frames);
  try
  {
    const AteResult ate = computeAte(truth, estimate);
    result.ate_rmse = ate.rmse;
    result.ate_max = ate.max;
  }
  catch (const std::exception&)
  {
  }
  return result;
}
}  // namespace

void sequenceSection(std::ostringstream& md, SimulatedFrames& sim, const Options& options)
{
  const double seconds = options.quick ? 2.0 : 6.0;
  md << "\n## 3. fbr_icp on a simulated sequence at 1/5 of the frames\n\n"
     << "Frames 0, 5, 10, … of the scripted path (noise on), the first " << seconds
     << " s, each step 5 times the motion a 30 Hz camera has between frames; then every 10th and every 15th frame, "
        "to find where each method loses track. Each frame goes through the chain's path (organized normals, 1 cm "
        "voxel grid, our features for fbr_icp) into `kinect_mapping::Odometry` with default settings but the "
        "method and the recovery: icp alone; icp whose failed frames are retried with FBR against the keyframe "
        "(`recover_with_fbr`, the default; features computed only for those frames); fbr_icp. Tracked: frames whose "
        "registration was accepted. ATE: RMSE of the positions after a rigid alignment (trajectory.h), over all "
        "frames (an untracked frame keeps the previous pose).\n\n"
     << "| frames used | method | frames | tracked | keyframes | ATE RMSE (cm) | ATE max (cm) | ms per frame | "
        "first frame not tracked |\n|---|---|---:|---:|---:|---:|---:|---:|---|\n";
  struct Variant
  {
    RegistrationMethod method;
    bool recover;
    const char* name;
  };
  const Variant variants[] = {{RegistrationMethod::Icp, false, "icp, no recovery"},
                              {RegistrationMethod::Icp, true, "icp + FBR recovery (default)"},
                              {RegistrationMethod::FbrIcp, true, "fbr_icp"}};
  for (int step : {5, 10, 15})
    for (const Variant& variant : variants)
    {
      const int frames = static_cast<int>(seconds * 30.0 / step) + 1;
      std::fprintf(stderr, "  sequence 1/%d %s\n", step, variant.name);
      const SequenceResult r = runSequence(sim, variant.method, variant.recover, step, frames);
      md << "| 1/" << step << " | " << variant.name << " | " << r.frames << " | " << r.tracked << " | "
         << r.keyframes << " | " << format("%.1f", r.ate_rmse * 100.0) << " | " << format("%.1f", r.ate_max * 100.0)
         << " | " << format("%.0f", r.ms_per_frame) << " | " << (r.first_loss.empty() ? "–" : r.first_loss) << " |\n";
    }
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
