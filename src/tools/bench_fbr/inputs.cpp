#include "inputs.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>

#include <pcl/common/transforms.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
namespace
{
CapturePtr capture(Cloud::ConstPtr cloud, bool organized)
{
  auto c = std::make_shared<Capture>();
  c->cloud = std::move(cloud);
  c->organized = organized;
  return c;
}

// What a camera at T_a_b (camera b's pose in camera a's frame) sees of the points of organized frame
// `a`: every point moved into b's frame and z-buffered into b's image, each over a 2x2 pixel footprint
// so that moving closer leaves no holes through which hidden background would show. The measurements
// (and their noise) are the same in both frames; the view, the occlusions and the pixel and voxel
// sampling differ.
Cloud::Ptr reproject(const Cloud& a, const Isometry& T_a_b, const CameraIntrinsics& k)
{
  auto b = std::make_shared<Cloud>();
  b->width = k.width;
  b->height = k.height;
  b->is_dense = false;
  Point empty;
  empty.x = empty.y = empty.z = std::numeric_limits<float>::quiet_NaN();
  b->points.assign(static_cast<size_t>(k.width) * k.height, empty);
  const Eigen::Isometry3f T_b_a = T_a_b.inverse().cast<float>();
  for (const Point& p : a)
  {
    if (!p.getVector3fMap().allFinite()) continue;
    const Eigen::Vector3f q = T_b_a * p.getVector3fMap();
    if (q.z() < 0.1f) continue;
    const int u0 = static_cast<int>(std::floor(k.fx * q.x() / q.z() + k.cx));
    const int v0 = static_cast<int>(std::floor(k.fy * q.y() / q.z() + k.cy));
    for (int v = v0; v <= v0 + 1; ++v)
      for (int u = u0; u <= u0 + 1; ++u)
      {
        if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
        Point& slot = b->points[static_cast<size_t>(v) * k.width + u];
        if (std::isfinite(slot.z) && slot.z <= q.z()) continue;
        slot = p;
        slot.getVector3fMap() = q;
      }
  }
  return b;
}

// Camera motions of up to `max_deg` and `max_m`: the angle and the distance of motion `first + i`
// cycle through a third, two thirds and all of the bound, about and along random directions.
std::vector<Isometry> cameraMotions(int first, int count, double max_deg, double max_m, unsigned seed)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  std::vector<Isometry> motions;
  for (int i = first; i < first + count; ++i)
  {
    const double fraction = (1 + i % 3) / 3.0;
    const Eigen::Vector3d axis = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    const Eigen::Vector3d direction = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    Isometry M = Isometry::Identity();
    M.linear() = Eigen::AngleAxisd(fraction * max_deg * M_PI / 180.0, axis).toRotationMatrix();
    M.translation() = direction * (fraction * max_m);
    motions.push_back(M);
  }
  return motions;
}
}  // namespace

const CloudNormal::Ptr& Capture::at(double voxel) const
{
  auto found = prepared.find(voxel);
  if (found != prepared.end()) return found->second;
  DownsampleSettings down;
  down.voxel_size = voxel;
  CloudNormal::Ptr cloud_normals;
  if (organized)
    cloud_normals = downsampleWithNormals(*cloud, OrganizedNormalSettings(), down);
  else
  {
    down.min_range = 0.0;
    down.max_range = 1e9;
    NormalSettings normals;
    normals.radius = 2.5 * voxel;
    cloud_normals = computeNormals(*downsample(*cloud, down), normals);
  }
  return prepared[voxel] = cloud_normals;
}

Cloud::Ptr SimulatedFrames::cloud(int index)
{
  renderFrame(scene, pose(index), camera, static_cast<unsigned>(index), &frame);
  const DepthImageView view{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                            2 * frame.width, DepthEncoding::Millimetres16};
  std::string error;
  Cloud::Ptr cloud = depthToCloud(view, camera.intrinsics, DepthToCloudSettings(), nullptr, &error);
  if (!cloud) throw std::runtime_error("simulated frame " + std::to_string(index) + ": " + error);
  return cloud;
}

std::vector<Frame> realFrames(const std::string& data)
{
  std::vector<Frame> frames;
  const CameraIntrinsics kinect;  // 525, 319.5, 239.5
  for (int i = 1; i <= 5; i += 2)
    frames.push_back({"pairwise/capture000" + std::to_string(i), loadPcd(data + "/pcl/pairwise/capture000" +
                                                                          std::to_string(i) + ".pcd"),
                      kinect});
  CameraIntrinsics grabber;
  grabber.cx = 320.0;
  grabber.cy = 240.0;
  frames.push_back({"grabber frame 1",
                    loadPcd(data + "/pcl/grabber_sequences/pcd/frame_20121214T142255.814212.pcd"), grabber});
  frames.push_back({"objects/office1", loadPcd(data + "/pcl/objects/office1.pcd"), kinect});
  frames.push_back({"objects/milk_cartoon_all_small_clorox",
                    loadPcd(data + "/pcl/objects/milk_cartoon_all_small_clorox.pcd"), kinect});
  return frames;
}

PairSet knownMotionPairs(const std::vector<Frame>& frames, int per_frame)
{
  PairSet set;
  set.name = "real, known motion";
  set.description = "real Kinect frames (pcl/pairwise captures 1, 3, 5; the grabber sequence's first frame; "
                    "objects/office1; the milk table-top scene), each against the view of its own points from a "
                    "camera moved by a known motion of up to 15° and 30 cm (rotation about, translation along "
                    "random directions); the second view is the first one's points z-buffered into the moved "
                    "camera, so both hold the same sensor noise";
  unsigned seed = 7;
  int motions = 0;
  for (const Frame& frame : frames)
  {
    const CapturePtr target = capture(frame.cloud, true);
    for (const Isometry& motion : cameraMotions(motions, per_frame, 15.0, 0.30, seed++))
    {
      Pair pair;
      char name[160];
      std::snprintf(name, sizeof(name), "%s, %.0f° %.0f cm", frame.name.c_str(),
                    rotationErrorDeg(motion, Isometry::Identity()), motion.translation().norm() * 100.0);
      pair.name = name;
      pair.target = target;
      pair.source = capture(reproject(*frame.cloud, motion, frame.intrinsics), true);
      pair.truth = motion;
      pair.has_truth = true;
      set.pairs.push_back(pair);
    }
    motions += per_frame;
  }
  return set;
}

PairSet consecutivePairs(const std::string& data)
{
  PairSet set;
  set.name = "real, consecutive";
  set.description = "consecutive real Kinect frames: pcl/pairwise 1→2 … 4→5 (a room, the camera turning) and the "
                    "grabber sequence 1→2, 2→3 (0.25 s apart); no ground truth, so the reference is the "
                    "best-fitting of our point-to-plane ICP runs started from every method's estimate and from "
                    "the identity";
  std::vector<CapturePtr> room;
  for (int i = 1; i <= 5; ++i)
    room.push_back(capture(loadPcd(data + "/pcl/pairwise/capture000" + std::to_string(i) + ".pcd"), true));
  for (int i = 0; i + 1 < 5; ++i)
    set.pairs.push_back({"pairwise " + std::to_string(i + 1) + "→" + std::to_string(i + 2), room[i], room[i + 1]});
  const char* const files[] = {"frame_20121214T142255.814212.pcd", "frame_20121214T142256.068683.pcd",
                               "frame_20121214T142256.332395.pcd"};
  std::vector<CapturePtr> grabber;
  for (const char* file : files)
    grabber.push_back(capture(loadPcd(data + "/pcl/grabber_sequences/pcd/" + file), true));
  for (int i = 0; i + 1 < 3; ++i)
    set.pairs.push_back(
        {"grabber " + std::to_string(i + 1) + "→" + std::to_string(i + 2), grabber[i], grabber[i + 1]});
  return set;
}

PairSet milkPairs(const std::string& data, int count, double min_deg, double max_deg, double min_m, double max_m)
{
  PairSet set;
  set.name = min_deg >= 30.0 ? "milk, wide" : "milk";
  set.description = "pcl/objects/milk.pcd (a carton cropped from its scene) moved by known motions of " +
                    format("%.0f", min_deg) + "–" + format("%.0f", max_deg) + "° and " + format("%.0f", min_m * 100) +
                    "–" + format("%.0f", max_m * 100) +
                    " cm about its centroid, against the whole scene milk_cartoon_all_small_clorox.pcd; ours "
                    "with object-sized settings (every point a keypoint, histograms over 5 voxels, normals over 2, "
                    "as test_fbr), the others as everywhere";
  const Cloud::Ptr scene = loadPcd(data + "/pcl/objects/milk_cartoon_all_small_clorox.pcd");
  const Cloud::Ptr model = loadPcd(data + "/pcl/objects/milk.pcd");
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : *model) centroid += p.getVector3fMap().cast<double>();
  centroid /= std::max<size_t>(1, model->size());
  const CapturePtr target = capture(scene, false);
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss;
  for (int i = 0; i < count; ++i)
  {
    const double fraction = count > 1 ? static_cast<double>(i) / (count - 1) : 1.0;
    const double degrees = min_deg + (max_deg - min_deg) * fraction, metres = min_m + (max_m - min_m) * fraction;
    Isometry M = Isometry::Identity();
    M.linear() = Eigen::AngleAxisd(degrees * M_PI / 180.0,
                                   Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized())
                     .toRotationMatrix();
    M.translation() = centroid + Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized() * metres -
                      M.linear() * centroid;
    auto moved = std::make_shared<Cloud>();
    pcl::transformPointCloud(*model, *moved, M.matrix().cast<float>());
    char name[64];
    std::snprintf(name, sizeof(name), "%.0f° %.0f cm", degrees, metres * 100.0);
    Pair pair;
    pair.name = name;
    pair.target = target;
    pair.source = capture(moved, false);
    pair.truth = M.inverse();
    pair.has_truth = true;
    pair.object_scale = true;
    set.pairs.push_back(pair);
  }
  return set;
}

PairSet noOverlapPairs(const std::string& data)
{
  PairSet set;
  set.name = "real, unrelated scenes";
  set.description = "real Kinect frames of different scenes against each other (pcl/pairwise room, objects/office1, "
                    "the milk table-top scene, the grabber sequence): every converged answer is wrong";
  const CapturePtr room1 = capture(loadPcd(data + "/pcl/pairwise/capture0001.pcd"), true);
  const CapturePtr room4 = capture(loadPcd(data + "/pcl/pairwise/capture0004.pcd"), true);
  const CapturePtr office = capture(loadPcd(data + "/pcl/objects/office1.pcd"), true);
  const CapturePtr milk = capture(loadPcd(data + "/pcl/objects/milk_cartoon_all_small_clorox.pcd"), true);
  const CapturePtr grabber =
      capture(loadPcd(data + "/pcl/grabber_sequences/pcd/frame_20121214T142255.814212.pcd"), true);
  set.pairs = {{"office → room 1", room1, office}, {"room 4 → office", office, room4},
               {"milk scene → room 4", room4, milk}, {"grabber → office", office, grabber},
               {"room 1 → grabber", grabber, room1}, {"milk scene → grabber", grabber, milk}};
  return set;
}

PairSet simulatedPairs(SimulatedFrames& sim, int gap, int count)
{
  PairSet set;
  set.name = "simulated";
  set.real = false;
  set.description = "simulated Kinect frames (noise on) of the scripted path, frame i against frame i+" +
                    std::to_string(gap) + " (" + format("%.2f", gap / 30.0) +
                    " s apart), starts spread over the loop; exact ground truth";
  const int period = static_cast<int>(scriptedPathDuration() * 30.0);
  for (int k = 0; k < count; ++k)
  {
    const int start = (k * period) / count + 3;
    Pair pair;
    pair.name = std::to_string(start) + "→" + std::to_string(start + gap);
    pair.target = capture(sim.cloud(start), true);
    pair.source = capture(sim.cloud(start + gap), true);
    pair.truth = SimulatedFrames::pose(start).inverse() * SimulatedFrames::pose(start + gap);
    pair.has_truth = true;
    set.pairs.push_back(pair);
  }
  return set;
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
