#include "simulated.h"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include <kinect_mapping/pipeline.h>

#include "../bench_common.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
namespace
{
// RPE windows (s): long enough to average the per-frame noise, short enough to stay local.
constexpr double kRpeDelta = 1.0;
constexpr double kRate = 30.0;

struct PipelineRun
{
  RegistrationMethod method;
  LocalModelType local_model;
  double photometric_weight;
  bool loop_closure;
  std::unique_ptr<MappingPipeline> pipeline;
  double milliseconds = 0.0;
  long tracked = 0;
};

// The ground-truth pose at a stamp of `truth`, found by associateTimestamps' rule.
const StampedPose* poseAt(const Trajectory& truth, double stamp)
{
  std::vector<double> stamps;
  for (const StampedPose& p : truth) stamps.push_back(p.timestamp);
  const std::vector<Match> match = associateTimestamps(stamps, {stamp});
  return match.empty() ? nullptr : &truth[match.front().first];
}
}  // namespace

void addTrajectoryErrors(const Trajectory& truth, const Trajectory& estimate, Row* row)
{
  try
  {
    const AteResult ate = computeAte(truth, estimate);
    row->ate_rmse_m = ate.rmse;
    row->ate_max_m = ate.max;
  }
  catch (const std::exception&)
  {
  }
  try
  {
    RpeSettings rpe;
    rpe.delta = kRpeDelta;
    const RpeResult result = computeRpe(truth, estimate, rpe);
    row->rpe_translation_m = result.translation_rmse / kRpeDelta;
    row->rpe_rotation_deg = result.rotation_rmse_deg / kRpeDelta;
  }
  catch (const std::exception&)
  {
  }
  if (estimate.size() < 2) return;
  // Both trajectories from the estimate's first pose: the error the motion built up to its last one.
  const StampedPose* first = poseAt(truth, estimate.front().timestamp);
  const StampedPose* last = poseAt(truth, estimate.back().timestamp);
  if (!first || !last) return;
  double length = 0.0;
  for (size_t i = 1; i < truth.size(); ++i)
    if (truth[i - 1].timestamp >= first->timestamp && truth[i].timestamp <= last->timestamp)
      length += (truth[i].pose.translation() - truth[i - 1].pose.translation()).norm();
  const Isometry moved_truth = first->pose.inverse() * last->pose;
  const Isometry moved_estimate = estimate.front().pose.inverse() * estimate.back().pose;
  if (length > 0.0) row->drift_percent = 100.0 * translationError(moved_truth, moved_estimate) / length;
}

int Playback::framesFor(double duration) const
{
  return frames > 0 ? frames : std::max(2, static_cast<int>(duration * kRate / step));
}

std::vector<Row> simulatedRows(const std::string& path_name, const std::string& noise_model,
                               const std::vector<RegistrationMethod>& methods, const Playback& playback,
                               const std::vector<PeerOdometry>& peers)
{
  const bool with_color = !playback.photometric_weights.empty();
  const std::vector<double> weights =
      with_color ? playback.photometric_weights : std::vector<double>{playback.settings.odometry.icp.photometric_weight};
  std::vector<PipelineRun> runs;
  for (RegistrationMethod method : methods)
    for (LocalModelType local_model : playback.local_models)
      for (double weight : weights)
        for (bool loop_closure : {true, false})
        {
          if (!loop_closure && !playback.loop_closure_off) continue;
          PipelineSettings settings = playback.settings;
          settings.odometry.method = method;
          settings.odometry.local_model.type = local_model;
          settings.odometry.icp.photometric_weight = weight;
          settings.loop_closure.enabled = loop_closure;
          runs.push_back({method, local_model, weight, loop_closure, std::make_unique<MappingPipeline>(settings)});
        }

  const PathChoice path = simulatedPath(path_name, noise_model);
  const SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera = cameraWithNoise(noise_model);
  const bool color_offset = std::isfinite(playback.color_offset) && camera.noise_model == NoiseModel::kinect;
  if (color_offset) camera.kinect.color_offset = playback.color_offset;
  RenderedFrame frame;
  Trajectory truth;
  const int frames = playback.framesFor(path.duration);
  for (int i = 0; i < frames; ++i)
  {
    const int index = i * playback.step;
    const double t = index / kRate;
    // 0 is no stamp to the odometry.
    const double stamp = 1.0 + t;
    const Isometry pose = path.pose(t);
    truth.push_back({stamp, pose});
    renderFrame(scene, [&path, t](double offset) { return path.pose(t + offset); }, camera,
                static_cast<unsigned>(index), &frame);
    const DepthImageView view{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                              2 * frame.width, DepthEncoding::Millimetres16};
    const ColorImageView color{frame.rgb.data(), frame.width, frame.height, 3 * frame.width, false};
    for (PipelineRun& run : runs)
    {
      const PipelineFrameResult result =
          run.pipeline->process(view, camera.intrinsics, with_color ? &color : nullptr, stamp);
      run.milliseconds += result.times.total;
      run.tracked += !result.skipped && result.odometry.tracked ? 1 : 0;
    }
    for (const PeerOdometry& peer : peers) peer.frame(frame, camera.intrinsics, stamp);
    if ((i + 1) % 100 == 0 || i + 1 == frames)
      std::fprintf(stderr, "bench_accuracy: %s, %s: %d / %d frames\n", path.name.c_str(), noise_model.c_str(), i + 1,
                   frames);
  }

  std::vector<Row> rows;
  const std::string timing =
      color_offset ? " (color " + format("%g", 1e3 * playback.color_offset) + " ms after depth)" : "";
  const std::string input = "sim " + path.name + " (" + std::to_string(frames) + " frames at " +
                            format("%.3g", kRate / playback.step) + " Hz), noise " + noise_model + timing;
  for (const PipelineRun& run : runs)
  {
    Row row;
    row.input = input;
    row.method = toString(run.method);
    const std::string weight = with_color ? "photometric " + format("%g", run.photometric_weight) + ", " : "";
    row.setting = std::string(playback.local_models.size() > 1 ? "local model " + toString(run.local_model) + ", " : "") +
                  weight + (run.loop_closure ? "loop closure on" : "loop closure off");
    addTrajectoryErrors(truth, run.pipeline->trajectory(), &row);
    row.frames_per_second = run.milliseconds > 0.0 ? 1e3 * frames / run.milliseconds : std::nan("");
    row.tracked = run.tracked;
    row.total = frames;
    row.segments = static_cast<long>(run.pipeline->segmentCount());
    row.loops = static_cast<long>(run.pipeline->loopsClosed());
    rows.push_back(row);
  }
  for (const PeerOdometry& peer : peers)
  {
    Row row;
    row.input = input;
    row.method = peer.method;
    row.setting = "frame to frame, no loop closure";
    const Trajectory estimate = peer.trajectory();
    addTrajectoryErrors(truth, estimate, &row);
    const double ms = peer.milliseconds();
    row.frames_per_second = ms > 0.0 ? 1e3 * frames / ms : std::nan("");
    row.tracked = static_cast<long>(estimate.size());
    row.total = frames;
    rows.push_back(row);
  }
  return rows;
}
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
