#include "inputs.h"

#include <cmath>
#include <memory>
#include <stdexcept>

#include <pcl/common/transforms.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
namespace
{
// A motion by `degrees` about `axis` through `pivot`, then by `shift`.
Isometry motionAbout(const Eigen::Vector3d& pivot, const Eigen::Vector3d& axis, double degrees,
                     const Eigen::Vector3d& shift)
{
  Isometry M = Isometry::Identity();
  M.linear() = Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  M.translation() = pivot + shift - M.linear() * pivot;
  return M;
}

// The chain's preprocessing of a camera frame: image-neighbour normals, then the voxel grid.
CloudNormal::Ptr prepareOrganized(const Cloud& organized, double voxel)
{
  DownsampleSettings down;
  down.voxel_size = voxel;
  return downsampleWithNormals(organized, OrganizedNormalSettings(), down);
}

// An unorganized cloud: the voxel grid, then normals from a neighbour search.
CloudNormal::Ptr prepareUnorganized(const Cloud& cloud, double voxel)
{
  DownsampleSettings down;
  down.voxel_size = voxel;
  down.min_range = 0.0;
  down.max_range = 1e9;
  NormalSettings normals;
  normals.radius = 2.5 * voxel;
  return computeNormals(*downsample(cloud, down), normals);
}

CloudNormal::Ptr transformed(const CloudNormal& cloud, const Isometry& T)
{
  auto out = std::make_shared<CloudNormal>();
  pcl::transformPointCloudWithNormals(cloud, *out, T.matrix().cast<float>());
  return out;
}
}  // namespace

PairSet grabberPairs(const std::string& data, double voxel)
{
  PairSet set;
  set.voxel = voxel;
  set.name = "grabber";
  set.description = "pcl/grabber_sequences/pcd: 3 consecutive Kinect frames 0.25 s apart, pairs 1→2, 2→3, 1→3";
  const std::string dir = data + "/pcl/grabber_sequences/pcd/";
  const char* const files[] = {"frame_20121214T142255.814212.pcd", "frame_20121214T142256.068683.pcd",
                               "frame_20121214T142256.332395.pcd"};
  std::vector<CloudNormal::Ptr> frames;
  for (const char* file : files) frames.push_back(prepareOrganized(*loadPcd(dir + file), set.voxel));
  for (auto [a, b] : {std::pair<int, int>{0, 1}, {1, 2}, {0, 2}})
  {
    Pair pair;
    pair.name = std::to_string(a + 1) + "→" + std::to_string(b + 1);
    pair.target = frames[a];
    pair.source = frames[b];
    set.pairs.push_back(pair);
  }
  return set;
}

PairSet pairwisePairs(const std::string& data, double voxel)
{
  PairSet set;
  set.voxel = voxel;
  set.name = "pairwise";
  set.description = "pcl/pairwise: 5 Kinect captures of a room, camera turning; consecutive pairs 1→2 … 4→5";
  std::vector<CloudNormal::Ptr> frames;
  for (int i = 1; i <= 5; ++i)
    frames.push_back(
        prepareOrganized(*loadPcd(data + "/pcl/pairwise/capture000" + std::to_string(i) + ".pcd"), set.voxel));
  for (int i = 0; i + 1 < 5; ++i)
  {
    Pair pair;
    pair.name = std::to_string(i + 1) + "→" + std::to_string(i + 2);
    pair.target = frames[i];
    pair.source = frames[i + 1];
    set.pairs.push_back(pair);
  }
  return set;
}

PairSet milkPairs(const std::string& data)
{
  PairSet set;
  set.name = "milk";
  set.description = "pcl/objects/milk.pcd moved by known motions (2–10°, 2–20 cm, about its centroid) "
                    "against its scene milk_cartoon_all_small_clorox.pcd";
  set.voxel = 0.005;
  // The largest motion moves the carton 20 cm: every method must be able to reach that far.
  set.max_correspondence_distance = 0.25;
  // Three voxels: the Kinect default (4 cm) would round off the carton.
  set.target_plane_radius = 0.015;
  const CloudNormal::Ptr scene =
      prepareUnorganized(*loadPcd(data + "/pcl/objects/milk_cartoon_all_small_clorox.pcd"), set.voxel);
  const CloudNormal::Ptr model = prepareUnorganized(*loadPcd(data + "/pcl/objects/milk.pcd"), set.voxel);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : *model) centroid += p.getVector3fMap().cast<double>();
  centroid /= std::max<size_t>(1, model->size());
  struct Motion
  {
    double degrees;
    Eigen::Vector3d axis;
    double centimetres;
    Eigen::Vector3d direction;
  };
  const Motion motions[] = {{2, {0, 1, 0}, 2, {1, 0, 0}},      {4, {1, 0, 0}, 5, {0, 1, 1}},
                            {6, {0, 0, 1}, 8, {1, -1, 0}},     {8, {1, 1, 0}, 12, {-1, 0, 1}},
                            {10, {0, 1, 1}, 15, {1, 1, -1}},   {10, {1, 0, 1}, 20, {-1, 1, 0}}};
  for (const Motion& m : motions)
  {
    const Isometry moved = motionAbout(centroid, m.axis, m.degrees, m.direction.normalized() * m.centimetres / 100.0);
    Pair pair;
    char name[64];
    std::snprintf(name, sizeof(name), "%.0f° %.0f cm", m.degrees, m.centimetres);
    pair.name = name;
    pair.target = scene;
    pair.source = transformed(*model, moved);
    pair.has_truth = true;
    pair.truth = moved.inverse();
    set.pairs.push_back(pair);
  }
  return set;
}

Cloud::Ptr SimulatedFrames::cloud(int index, double* depth_to_cloud_ms)
{
  renderFrame(scene, pose(index), camera, static_cast<unsigned>(index), &frame);
  const DepthImageView view{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                            2 * frame.width, DepthEncoding::Millimetres16};
  std::string error;
  const auto start = Clock::now();
  // Without color, as the chain runs by default (depth_to_cloud/use_color: false).
  Cloud::Ptr cloud = depthToCloud(view, camera.intrinsics, DepthToCloudSettings(), nullptr, &error);
  if (depth_to_cloud_ms) *depth_to_cloud_ms = millisecondsSince(start);
  if (!cloud) throw std::runtime_error("simulated frame " + std::to_string(index) + ": " + error);
  return cloud;
}

PairSet simulatedPairs(SimulatedFrames& sim, int gap, int count, double voxel)
{
  PairSet set;
  set.voxel = voxel;
  set.name = "sim gap " + std::to_string(gap);
  set.description = "simulated Kinect (noise on), frames i → i+" + std::to_string(gap) +
                    " at 30 Hz, starts spread over the loop; exact ground truth";
  const int period = static_cast<int>(scriptedPathDuration() * 30.0);
  for (int k = 0; k < count; ++k)
  {
    const int start = (k * period) / count + 7 * gap;  // not the same starts for every gap
    Pair pair;
    pair.name = std::to_string(start) + "→" + std::to_string(start + gap);
    pair.target = prepareOrganized(*sim.cloud(start), set.voxel);
    pair.source = prepareOrganized(*sim.cloud(start + gap), set.voxel);
    pair.has_truth = true;
    pair.truth = SimulatedFrames::pose(start).inverse() * SimulatedFrames::pose(start + gap);
    set.pairs.push_back(pair);
  }
  return set;
}
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
