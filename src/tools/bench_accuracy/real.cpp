#include "real.h"

#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <utility>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/image_io.h>
#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/trajectory.h>

#include "../bench_common.h"
#include "simulated.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
namespace
{
struct Sequence
{
  std::string name;
  std::vector<std::string> frame_names;
  /// Each frame as the pipeline prepares it: normals from the image grid, then the voxel grid.
  std::vector<CloudNormal::Ptr> clouds;
};

CloudNormal::Ptr prepared(const Cloud& organized, const PipelineSettings& settings)
{
  return downsampleWithNormals(organized, settings.normals, settings.downsample);
}

// With `color_path`, the color image is read too, pixel for pixel with the depth image.
CloudNormal::Ptr fromDepthImage(const std::string& path, const CameraIntrinsics& intrinsics,
                                const PipelineSettings& settings, const std::string& color_path = "")
{
  const Image16 depth = readDepthImage(path);
  const DepthImageView view{reinterpret_cast<const uint8_t*>(depth.data.data()), depth.width, depth.height,
                            2 * depth.width, DepthEncoding::Millimetres16};
  Image8 rgb;
  ColorImageView color;
  if (!color_path.empty())
  {
    rgb = readColorImage(color_path, 3);
    color = {rgb.data.data(), rgb.width, rgb.height, 3 * rgb.width, false};
  }
  std::string error;
  const Cloud::Ptr cloud =
      depthToCloud(view, intrinsics, settings.depth_to_cloud, color_path.empty() ? nullptr : &color, &error);
  if (!cloud) throw std::runtime_error(path + ": " + error);
  return prepared(*cloud, settings);
}

std::vector<Sequence> loadSequences(const std::string& data, const PipelineSettings& settings, bool with_color)
{
  std::vector<Sequence> sequences;
  const auto load = [&](const std::string& name, const std::function<void(Sequence*)>& read) {
    Sequence sequence;
    sequence.name = name;
    try
    {
      read(&sequence);
      sequences.push_back(sequence);
    }
    catch (const std::exception& error)
    {
      std::fprintf(stderr, "bench_accuracy: warning: %s skipped: %s\n", name.c_str(), error.what());
    }
  };
  if (!with_color)
    load("pcl/pairwise", [&](Sequence* s) {
      for (int i = 1; i <= 5; ++i)
      {
        s->frame_names.push_back(std::to_string(i));
        s->clouds.push_back(
            prepared(*loadPcd(data + "/pcl/pairwise/capture000" + std::to_string(i) + ".pcd"), settings));
      }
    });
  load("pcl/grabber_sequences/tiff", [&](Sequence* s) {
    CameraIntrinsics grabber;
    grabber.cx = 320.0;
    grabber.cy = 240.0;
    const char* const stamps[] = {"20121214T142255.814212", "20121214T142256.068683", "20121214T142256.332395"};
    for (int i = 0; i < 3; ++i)
    {
      const std::string frame = data + "/pcl/grabber_sequences/tiff/frame_" + stamps[i];
      s->frame_names.push_back(std::to_string(i + 1));
      s->clouds.push_back(
          fromDepthImage(frame + "_depth.tiff", grabber, settings, with_color ? frame + "_rgb.tiff" : ""));
    }
  });
  load("slambook2/ch5_rgbd", [&](Sequence* s) {
    CameraIntrinsics slambook;
    slambook.fx = 518.0;
    slambook.fy = 519.0;
    slambook.cx = 325.5;
    slambook.cy = 253.5;
    for (int i = 1; i <= 5; ++i)
    {
      s->frame_names.push_back(std::to_string(i));
      const std::string folder = data + "/slambook2/ch5_rgbd/";
      s->clouds.push_back(fromDepthImage(folder + "depth/" + std::to_string(i) + ".pgm", slambook, settings,
                                         with_color ? folder + "color/" + std::to_string(i) + ".png" : ""));
    }
  });
  return sequences;
}

// The registrations of one sequence by one method, each pair once, as the odometry makes them.
class Registrations
{
public:
  Registrations(const Sequence& sequence, RegistrationMethod method, const PipelineSettings& settings)
    : sequence_(sequence), method_(method), settings_(settings)
  {
  }

  /// T_a_b, frame b registered onto frame a.
  const RegistrationResult& between(size_t a, size_t b)
  {
    const auto key = std::make_pair(a, b);
    auto found = results_.find(key);
    if (found != results_.end()) return found->second;
    const OdometrySettings& odometry = settings_.odometry;
    const RegistrationTarget target(sequence_.clouds[a], features(a), odometry.icp, odometry.verification);
    const Isometry identity = Isometry::Identity();
    const RegistrationResult result =
        registerVerified(target, *sequence_.clouds[b], features(b).get(), &identity, method_, odometry.icp,
                         odometry.fbr, odometry.verification);
    std::fprintf(stderr, "bench_accuracy: %s %s→%s %s: %s\n", sequence_.name.c_str(),
                 sequence_.frame_names[a].c_str(), sequence_.frame_names[b].c_str(), toString(method_).c_str(),
                 result.converged ? "verified" : result.reason.c_str());
    return results_[key] = result;
  }

private:
  std::shared_ptr<const FeatureSet> features(size_t frame)
  {
    if (method_ == RegistrationMethod::Icp) return nullptr;
    auto& cached = features_[frame];
    if (!cached) cached = std::make_shared<FeatureSet>(computeFeatures(*sequence_.clouds[frame], settings_.features));
    return cached;
  }

  const Sequence& sequence_;
  RegistrationMethod method_;
  const PipelineSettings& settings_;
  std::map<std::pair<size_t, size_t>, RegistrationResult> results_;
  std::map<size_t, std::shared_ptr<const FeatureSet>> features_;
};

// slambook2's pose.txt: `tx ty tz qx qy qz qw` per frame, stamped 1, 2, ... as the frames are numbered.
Trajectory slambookPoses(const std::string& data)
{
  const std::string path = data + "/slambook2/ch5_rgbd/pose.txt";
  std::FILE* file = std::fopen(path.c_str(), "r");
  if (!file) throw std::runtime_error(path + ": cannot open for reading");
  Trajectory poses;
  double v[7];
  while (std::fscanf(file, "%lf %lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6]) == 7)
  {
    StampedPose pose;
    pose.timestamp = static_cast<double>(poses.size() + 1);
    pose.pose.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
    pose.pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    poses.push_back(pose);
  }
  std::fclose(file);
  return poses;
}

// For each consecutive triple A, B, C of `sequence`: T_AC against T_AB·T_BC.
void appendTripleRows(const Sequence& sequence, RegistrationMethod method, const std::string& setting,
                      Registrations* registrations, std::vector<Row>* rows)
{
  for (size_t a = 0; a + 2 < sequence.clouds.size(); ++a)
  {
    const RegistrationResult& ab = registrations->between(a, a + 1);
    const RegistrationResult& bc = registrations->between(a + 1, a + 2);
    const RegistrationResult& ac = registrations->between(a, a + 2);
    Row row;
    row.input = sequence.name + " " + sequence.frame_names[a] + "-" + sequence.frame_names[a + 1] + "-" +
                sequence.frame_names[a + 2];
    row.method = toString(method);
    row.setting = setting;
    const Isometry chained = ab.T_target_source * bc.T_target_source;
    row.chain_translation_m = translationError(chained, ac.T_target_source);
    row.chain_rotation_deg = rotationErrorDeg(chained, ac.T_target_source);
    row.tracked = (ab.converged ? 1 : 0) + (bc.converged ? 1 : 0) + (ac.converged ? 1 : 0);
    row.total = 3;
    rows->push_back(row);
  }
}

// slambook2's consecutive registrations chained into a trajectory against its pose.txt.
Row slambookCoarseRow(const std::string& data, const Sequence& sequence, RegistrationMethod method,
                      const std::string& setting, Registrations* registrations)
{
  const Trajectory truth = slambookPoses(data);
  Trajectory estimate = {{1.0, Isometry::Identity()}};
  Row row;
  row.input = "slambook2/ch5_rgbd against pose.txt (**coarse reference**, 4–11 cm off)";
  row.method = toString(method);
  row.setting = setting;
  row.tracked = 0;
  row.total = static_cast<long>(sequence.clouds.size()) - 1;
  for (size_t a = 0; a + 1 < sequence.clouds.size(); ++a)
  {
    const RegistrationResult& step = registrations->between(a, a + 1);
    row.tracked += step.converged ? 1 : 0;
    estimate.push_back({estimate.back().timestamp + 1.0, estimate.back().pose * step.T_target_source});
  }
  addTrajectoryErrors(truth, estimate, &row);
  // The frames are no time apart that a rate could be read from.
  row.rpe_translation_m = row.rpe_rotation_deg = std::nan("");
  return row;
}
}  // namespace

std::vector<Row> realRows(const std::string& data, const std::vector<RegistrationMethod>& methods,
                          const PipelineSettings& base, const std::vector<double>& photometric_weights)
{
  const bool with_color = !photometric_weights.empty();
  const std::vector<Sequence> sequences = loadSequences(data, base, with_color);
  const std::vector<double> weights =
      with_color ? photometric_weights : std::vector<double>{base.odometry.icp.photometric_weight};
  const auto named = [with_color](const std::string& setting, double weight) {
    return with_color ? setting + ", photometric " + format("%g", weight) : setting;
  };
  std::vector<Row> rows, coarse;
  for (const Sequence& sequence : sequences)
    for (RegistrationMethod method : methods)
      for (double weight : weights)
      {
        PipelineSettings settings = base;
        settings.odometry.icp.photometric_weight = weight;
        Registrations registrations(sequence, method, settings);
        appendTripleRows(sequence, method, named("chained triple, from the identity", weight), &registrations, &rows);
        if (sequence.name != "slambook2/ch5_rgbd") continue;
        try
        {
          coarse.push_back(
              slambookCoarseRow(data, sequence, method, named("consecutive pairs chained", weight), &registrations));
        }
        catch (const std::exception& error)
        {
          std::fprintf(stderr, "bench_accuracy: warning: slambook2 coarse reference skipped: %s\n", error.what());
        }
      }
  rows.insert(rows.end(), coarse.begin(), coarse.end());
  return rows;
}
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
