#include <kinect_mapping/pipeline.h>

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
  append(&problems, readOdometrySettings(SectionParameters(source, "registration"), &settings->odometry));
  // A recovery by FBR describes frames as the Features nodelet would.
  settings->odometry.features = settings->features;
  append(&problems, readVoxelMapSettings(SectionParameters(source, "map_accumulator"), &settings->map));
  return problems;
}

MappingPipeline::MappingPipeline(const PipelineSettings& settings)
  : settings_(settings), odometry_(settings.odometry), map_(settings.map)
{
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
  const Cloud::Ptr organized = depthToCloud(depth, intrinsics, settings_.depth_to_cloud, color, &error);
  result.times.depth_to_cloud = watch.lap();
  if (!organized) return skip(error);

  const CloudNormal::Ptr with_normals = downsampleWithNormals(*organized, settings_.normals, settings_.downsample);
  result.times.downsample = watch.lap();
  if (with_normals->size() < 3) return skip("no valid point with a normal in range");

  OdometryFrame frame;
  frame.stamp = stamp;
  frame.cloud = with_normals;
  if (settings_.odometry.method != RegistrationMethod::Icp)
    frame.features = std::make_shared<FeatureSet>(computeFeatures(*with_normals, settings_.features));
  result.times.features = watch.lap();

  result.odometry = odometry_.track(frame);
  result.times.registration = watch.lap();
  if (result.odometry.restarted) map_.clear();
  if (result.odometry.tracked && result.odometry.keyframe)
    map_.insertKeyframe(*with_normals, result.odometry.T_odom_camera, stamp);
  result.times.map = watch.lap();
  finish();
  return result;
}
}  // namespace kinect_mapping
