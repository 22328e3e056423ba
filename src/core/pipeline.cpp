#include <kinect_mapping/pipeline.h>

#include <algorithm>
#include <chrono>

namespace kinect_mapping
{
namespace
{
void append(std::vector<std::string>* all, const std::vector<std::string>& more)
{
  all->insert(all->end(), more.begin(), more.end());
}

class Stopwatch
{
public:
  double lap()
  {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};
}  // namespace

std::vector<std::string> readPipelineSettings(const ParameterSource& source, PipelineSettings* settings)
{
  std::vector<std::string> problems;
  append(&problems, readDepthToCloudSettings(SectionParameters(source, "depth_to_cloud"), &settings->depth_to_cloud));
  append(&problems, readDownsampleSettings(SectionParameters(source, "downsample"), &settings->downsample));
  append(&problems, readOrganizedNormalSettings(SectionParameters(source, "downsample"), &settings->normals));
  append(&problems, readFeatureSettings(SectionParameters(source, "features"), &settings->features));
  append(&problems, readOdometrySettings(SectionParameters(source, "odometry", "registration"), &settings->odometry));
  // A recovery by FBR describes frames as the Features nodelet would.
  settings->odometry.features = settings->features;
  append(&problems, readVoxelMapSettings(SectionParameters(source, "map_accumulator"), &settings->map));
  settings->loop_closure.features = settings->features;
  settings->loop_closure.fbr = settings->odometry.fbr;
  settings->loop_closure.icp = settings->odometry.icp;
  settings->loop_closure.verification = settings->odometry.verification;
  // Loop closure runs in the map accumulator: its parameters are that nodelet's ~loop_closure/...
  append(&problems, readLoopClosureSettings(SectionParameters(source, "map_accumulator/loop_closure"),
                                            &settings->loop_closure));
  return problems;
}

MappingPipeline::MappingPipeline(const PipelineSettings& settings)
  : settings_(settings), odometry_(settings.odometry), map_(settings.map), mapper_(settings.loop_closure)
{
}

std::vector<MappingPipeline::SegmentPose> MappingPipeline::segmented() const
{
  Trajectory odometry;
  std::vector<bool> after_loss;
  odometry.reserve(frames_.size());
  after_loss.reserve(frames_.size());
  for (const TrackedFrame& frame : frames_)
  {
    odometry.push_back({frame.stamp, frame.T_odom_camera});
    after_loss.push_back(frame.after_loss);
  }
  const std::vector<KeyframeMapper::PlacedPose> placed = mapper_.placePoses(odometry, after_loss);
  std::vector<SegmentPose> poses;
  poses.reserve(placed.size());
  for (size_t i = 0; i < placed.size(); ++i)
    poses.push_back({segment_offset_ + placed[i].segment, placed[i].corrected, odometry[i]});
  return poses;
}

namespace
{
// Every pose of the parts, in order.
template <typename Pose, typename Take>
void forEach(const std::vector<Pose>& before, const std::vector<Pose>& now, Take take)
{
  for (const Pose& pose : before) take(pose);
  for (const Pose& pose : now) take(pose);
}
}  // namespace

bool MappingPipeline::settleMap()
{
  return mapper_.rebuildNeeded(map_, 0.5 * map_.settings().voxel_size) && map_.rebuild(mapper_.mapPoses());
}

Trajectory MappingPipeline::trajectory() const
{
  Trajectory trajectory;
  forEach(before_restart_, segmented(), [&](const SegmentPose& p) {
    if (p.segment == 0) trajectory.push_back(p.corrected);
  });
  return trajectory;
}

Trajectory MappingPipeline::odometryTrajectory() const
{
  Trajectory trajectory;
  forEach(before_restart_, segmented(), [&](const SegmentPose& p) {
    if (p.segment == 0) trajectory.push_back(p.odometry);
  });
  return trajectory;
}

std::map<int, Trajectory> MappingPipeline::otherSegments() const
{
  std::map<int, Trajectory> segments;
  forEach(before_restart_, segmented(), [&](const SegmentPose& p) {
    if (p.segment != 0) segments[p.segment].push_back(p.corrected);
  });
  return segments;
}

size_t MappingPipeline::segmentCount() const
{
  return otherSegments().size() + (trajectory().empty() ? 0 : 1);
}

PipelineFrameResult MappingPipeline::process(const DepthImageView& depth, const CameraIntrinsics& intrinsics,
                                             const ColorImageView* color, double stamp)
{
  PipelineFrameResult result;
  Stopwatch watch;
  const auto finish = [&result, start = std::chrono::steady_clock::now()] {
    result.times.total =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };
  const auto skip = [&](const std::string& reason) {
    result.skipped = true;
    result.reason = reason;
    finish();
    return result;
  };

  std::string error;
  const bool converted = depthToCloud(depth, intrinsics, settings_.depth_to_cloud, color, &organized_, &error);
  result.times.depth_to_cloud = watch.lap();
  if (!converted) return skip(error);

  const CloudNormal::Ptr with_normals = downsampleWithNormals(organized_, settings_.normals, settings_.downsample);
  result.times.downsample = watch.lap();
  if (with_normals->size() < 3) return skip("no valid point with a normal in range");

  OdometryFrame frame;
  frame.stamp = stamp;
  frame.cloud = with_normals;
  frame.intrinsics = intrinsics;
  std::shared_ptr<FeatureSet> features;
  if (settings_.odometry.method != RegistrationMethod::Icp)
    frame.features = features = std::make_shared<FeatureSet>(computeFeatures(*with_normals, settings_.features));
  result.times.features = watch.lap();

  result.odometry = odometry_.track(frame);
  result.times.registration = watch.lap();
  if (result.odometry.dropped) return skip(result.odometry.reason);
  if (result.odometry.restarted)
  {
    // A new pass: its frames are in segments of their own, after the earlier passes'.
    const std::vector<SegmentPose> before = segmented();
    before_restart_.insert(before_restart_.end(), before.begin(), before.end());
    for (const SegmentPose& pose : before_restart_) segment_offset_ = std::max(segment_offset_, pose.segment + 1);
    frames_.clear();
    loops_before_restart_ += mapper_.loopsClosed();
    mapper_.clear();
    map_.clear();
    lost_since_keyframe_ = false;
  }
  // A keyframe that was not tracked: the odometry lost track and restarted from this frame.
  if (!result.odometry.tracked && result.odometry.keyframe) lost_since_keyframe_ = true;
  if (result.odometry.tracked && result.odometry.keyframe)
  {
    result.keyframe = mapper_.insertKeyframe(&map_, result.odometry.cloud, result.odometry.T_odom_camera, stamp, features,
                                             lost_since_keyframe_);
    lost_since_keyframe_ = false;
  }
  if (result.odometry.tracked) frames_.push_back({stamp, result.odometry.T_odom_camera, lost_since_keyframe_});
  result.times.map = watch.lap();
  finish();
  return result;
}
}  // namespace kinect_mapping
