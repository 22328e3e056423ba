// Benchmark of feature-based registration: our keypoints / descriptors / RANSAC against the paper's PCL
// recipe (NARF keypoints on a range image; PFH, FPFH or NARF descriptors; kd-tree correspondences;
// RANSAC rejection; SVD), PCL's SampleConsensusPrerejective and Open3D's FPFH + RANSAC, on real Kinect
// pairs and on simulated pairs with exact ground truth; then odometry with icp and fbr_icp on a
// simulated sequence played at a fifth of its frames.
//
// Not a test: the numbers depend on what else the machine is doing. Prints markdown.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/narf_descriptor.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/pfh.h>
#include <pcl/features/range_image_border_extractor.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/io/pcd_io.h>
#include <pcl/keypoints/narf_keypoint.h>
#include <pcl/range_image/range_image_planar.h>
#include <pcl/registration/correspondence_estimation.h>
#include <pcl/registration/correspondence_rejection_sample_consensus.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/registration/transformation_estimation_svd.h>
#include <pcl/search/kdtree.h>

#ifdef KINECT_MAPPING_HAVE_OPEN3D
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Random.h>
#endif

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/fbr.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/trajectory.h>

#include "bench_common.h"
#include "command_line.h"

using namespace kinect_mapping;
using namespace kinect_mapping::bench;

namespace
{
const char* const kUsage =
    "Usage: bench_fbr [--data DIR] [--out FILE.md] [--quick]\n"
    "\n"
    "Feature-based registration on real Kinect pairs and simulated pairs: the paper's Tables 1-3 (time per\n"
    "pair and correspondences surviving RANSAC, for voxel 5, 7 and 10 mm x NARF, PFH and FPFH) with our\n"
    "implementation and the paper's PCL recipe side by side; rotation / translation error and success rate\n"
    "per method, also for PCL's SampleConsensusPrerejective and Open3D's FPFH + RANSAC (when built with\n"
    "it); and odometry with icp and fbr_icp on a simulated sequence at a fifth of its frames. Prints\n"
    "markdown.\n"
    "\n";

constexpr double kSuccessDeg = 2.0;
constexpr double kSuccessMetres = 0.05;
const double kVoxels[] = {0.005, 0.007, 0.01};
constexpr double kMainVoxel = 0.01;

// The paper's Tables 1-3: seconds per pair and surviving correspondences, per voxel size above.
struct PaperRow
{
  double seconds;
  int correspondences;
};
const PaperRow kPaperNarf[] = {{1.3, 3}, {1.03, 3}, {0.99, 1}};
const PaperRow kPaperPfh[] = {{4.54, 2}, {2.92, 3}, {1.98, 3}};
const PaperRow kPaperFpfh[] = {{5.17, 2}, {3.19, 4}, {2.07, 2}};



// ---- Inputs ---------------------------------------------------------------------------------

// A capture as read from disk, prepared per voxel size on demand.
struct Capture
{
  Cloud::ConstPtr cloud;
  // Organized frames go through the chain's path (image-neighbour normals, then the voxel grid);
  // unorganized clouds through the voxel grid and a neighbour-search normal.
  bool organized = true;
  mutable std::map<double, CloudNormal::Ptr> prepared;

  const CloudNormal::Ptr& at(double voxel) const
  {
    auto found = prepared.find(voxel);
    if (found != prepared.end()) return found->second;
    DownsampleSettings down;
    down.leaf_size = voxel;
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
};
using CapturePtr = std::shared_ptr<const Capture>;

struct Pair
{
  std::string name;
  CapturePtr target, source;
  // T_target_source; for pairs without ground truth a reference found by ICP (see referenceFor).
  Isometry truth = Isometry::Identity();
  bool has_truth = false;
  // An object a few centimetres across: our features get radii of its size instead of a room's.
  bool object_scale = false;
};

struct PairSet
{
  std::string name;
  std::string description;
  bool real = true;
  std::vector<Pair> pairs;
};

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

struct Frame
{
  std::string name;
  Cloud::ConstPtr cloud;
  CameraIntrinsics intrinsics;
};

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

PairSet milkPairs(const std::string& data, int count)
{
  PairSet set;
  set.name = "milk";
  set.description = "pcl/objects/milk.pcd (a carton cropped from its scene) moved by known motions of 10–30° and "
                    "5–20 cm about its centroid, against the whole scene milk_cartoon_all_small_clorox.pcd; ours "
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
    const double degrees = 10.0 + 20.0 * fraction, metres = 0.05 + 0.15 * fraction;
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

struct SimulatedFrames
{
  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  RenderedFrame frame;

  // The organized cloud of frame `index` of the scripted path at 30 Hz (noise on).
  Cloud::Ptr cloud(int index)
  {
    renderFrame(scene, pose(index), camera, static_cast<unsigned>(index), &frame);
    const DepthImageView view{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                              2 * frame.width, DepthEncoding::Millimetres16};
    std::string error;
    Cloud::Ptr cloud = depthToCloud(view, camera.intrinsics, DepthToCloudSettings(), nullptr, &error);
    if (!cloud) throw std::runtime_error("simulated frame " + std::to_string(index) + ": " + error);
    return cloud;
  }

  static Isometry pose(int index) { return scriptedCameraPose(index / 30.0); }
};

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

// ---- Methods --------------------------------------------------------------------------------

struct Outcome
{
  Isometry T = Isometry::Identity();
  bool converged = false;
  int inliers = 0;
  double ms = 0.0;
  std::string note;
};

Outcome ours(const Pair& pair, double voxel, DescriptorType descriptor, bool refine_with_icp = false)
{
  const CloudNormal::Ptr& target = pair.target->at(voxel);
  const CloudNormal::Ptr& source = pair.source->at(voxel);
  FeatureSettings features;
  features.voxel_size = voxel;
  features.descriptor_type = descriptor;
  if (pair.object_scale)
  {
    // As test_fbr does for the carton: every point a keypoint, histograms over 5 voxels from normals
    // over 2 (NARF: 15 cm patches).
    features.keypoint_radius = voxel;
    features.max_keypoints = 1 << 20;
    features.descriptor_spacing = voxel;
    features.descriptor_radius = descriptor == DescriptorType::Narf ? 0.15 : 5.0 * voxel;
    features.normal_radius = 2.0 * voxel;
  }
  FbrSettings fbr;
  fbr.voxel_size = voxel;
  const auto start = Clock::now();
  const FeatureSet target_features = computeFeatures(*target, features);
  const FeatureSet source_features = computeFeatures(*source, features);
  const RegistrationResult result = alignFeatures(target_features, source_features, fbr);
  Outcome out;
  out.T = result.T_target_source;
  out.converged = result.converged;
  out.inliers = result.inliers;
  out.note = result.reason;
  if (refine_with_icp && result.converged)
  {
    IcpSettings icp;
    const RegistrationResult refined = alignIcp(target, *source, result.T_target_source, icp);
    if (refined.converged) out.T = refined.T_target_source;
  }
  out.ms = millisecondsSince(start);
  return out;
}

// -- The paper's recipe, with PCL's classes and PCL's defaults where the paper gives no value.

using Xyz = pcl::PointCloud<pcl::PointXYZ>;
using PclNormals = pcl::PointCloud<pcl::Normal>;

// The range image NARF runs on: the downsampled cloud through a pinhole at the origin, rescaled so one
// pixel spans about one voxel at the near end of the depths (as our features do, so that the voxel
// grid's spacing leaves no holes for NARF to read as borders).
std::unique_ptr<pcl::RangeImagePlanar> pclRangeImage(const Xyz& cloud, double voxel)
{
  std::vector<float> depths;
  for (const auto& p : cloud)
    if (p.z > 0.0f) depths.push_back(p.z);
  if (depths.empty()) return nullptr;
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 10, depths.end());
  const CameraIntrinsics k;
  const double scale = std::min(1.0, depths[depths.size() / 10] / (voxel * k.fx));
  auto image = std::make_unique<pcl::RangeImagePlanar>();
  image->createFromPointCloudWithFixedSize(
      cloud, std::max(1, static_cast<int>(std::lround(k.width * scale))),
      std::max(1, static_cast<int>(std::lround(k.height * scale))), static_cast<float>((k.cx + 0.5) * scale - 0.5),
      static_cast<float>((k.cy + 0.5) * scale - 0.5), static_cast<float>(k.fx * scale),
      static_cast<float>(k.fy * scale), Eigen::Affine3f::Identity(), pcl::RangeImage::CAMERA_FRAME);
  image->setUnseenToMaxRange();
  return image;
}

// The PCL tutorials' NARF support size.
constexpr float kNarfSupportSize = 0.2f;

struct PclFrame
{
  Xyz::Ptr cloud;
  PclNormals::Ptr normals;
  std::unique_ptr<pcl::RangeImagePlanar> image;
  pcl::Indices image_keypoints;  // NARF keypoints as range image indices
  Xyz::Ptr keypoints;
};

PclFrame pclNarfFrame(const CloudNormal& prepared, double voxel, bool normals)
{
  PclFrame f;
  f.cloud.reset(new Xyz);
  pcl::copyPointCloud(prepared, *f.cloud);
  f.image = pclRangeImage(*f.cloud, voxel);
  f.keypoints.reset(new Xyz);
  if (!f.image) return f;
  pcl::RangeImageBorderExtractor border_extractor;
  pcl::NarfKeypoint detector(&border_extractor);
  detector.setRangeImage(f.image.get());
  detector.getParameters().support_size = kNarfSupportSize;
  pcl::PointCloud<int> indices;
  detector.compute(indices);
  for (int index : indices)
  {
    f.image_keypoints.push_back(index);
    const auto& p = (*f.image)[index];
    f.keypoints->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  }
  if (normals)
  {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimation;
    estimation.setInputCloud(f.cloud);
    estimation.setRadiusSearch(3.0 * voxel);
    estimation.setNumberOfThreads(2);
    f.normals.reset(new PclNormals);
    estimation.compute(*f.normals);
  }
  return f;
}

template <typename Signature>
typename pcl::PointCloud<Signature>::Ptr pclHistograms(const PclFrame& f, double voxel)
{
  typename pcl::PointCloud<Signature>::Ptr out(new pcl::PointCloud<Signature>);
  if (f.keypoints->empty()) return out;
  using Estimator = std::conditional_t<std::is_same<Signature, pcl::FPFHSignature33>::value,
                                       pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, Signature>,
                                       pcl::PFHEstimation<pcl::PointXYZ, pcl::Normal, Signature>>;
  Estimator estimator;
  estimator.setInputCloud(f.keypoints);
  estimator.setSearchSurface(f.cloud);
  estimator.setInputNormals(f.normals);
  estimator.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  estimator.setRadiusSearch(5.0 * voxel);
  estimator.compute(*out);
  return out;
}

pcl::PointCloud<pcl::Narf36>::Ptr pclNarfDescriptors(PclFrame& f)
{
  pcl::PointCloud<pcl::Narf36>::Ptr out(new pcl::PointCloud<pcl::Narf36>);
  if (f.image_keypoints.empty()) return out;
  pcl::NarfDescriptor descriptor(f.image.get(), &f.image_keypoints);
  descriptor.getParameters().support_size = kNarfSupportSize;
  descriptor.getParameters().rotation_invariant = true;
  descriptor.compute(*out);
  // NarfDescriptor keeps only keypoints it could describe, with their own positions.
  f.keypoints.reset(new Xyz);
  for (const auto& d : *out) f.keypoints->push_back(pcl::PointXYZ(d.x, d.y, d.z));
  return out;
}

// Keypoints whose histogram came out NaN (too few neighbours) would poison the kd-tree.
template <typename Signature>
void dropNonFinite(Xyz::Ptr* keypoints, typename pcl::PointCloud<Signature>::Ptr* descriptors)
{
  Xyz::Ptr kept(new Xyz);
  typename pcl::PointCloud<Signature>::Ptr kept_descriptors(new pcl::PointCloud<Signature>);
  const pcl::DefaultPointRepresentation<Signature> representation;
  std::vector<float> values(representation.getNumberOfDimensions());
  for (size_t i = 0; i < (*descriptors)->size(); ++i)
  {
    representation.copyToFloatArray((**descriptors)[i], values.data());
    if (!std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); })) continue;
    kept->push_back((**keypoints)[i]);
    kept_descriptors->push_back((**descriptors)[i]);
  }
  *keypoints = kept;
  *descriptors = kept_descriptors;
}

// Kd-tree correspondences, RANSAC rejection (PCL's defaults: 5 cm, 1000 iterations), SVD on the rest.
template <typename Signature>
Outcome pclMatch(Xyz::Ptr target_keypoints, typename pcl::PointCloud<Signature>::Ptr target_descriptors,
                 Xyz::Ptr source_keypoints, typename pcl::PointCloud<Signature>::Ptr source_descriptors)
{
  Outcome out;
  dropNonFinite<Signature>(&target_keypoints, &target_descriptors);
  dropNonFinite<Signature>(&source_keypoints, &source_descriptors);
  if (target_descriptors->size() < 3 || source_descriptors->size() < 3)
  {
    out.note = "fewer than 3 keypoints";
    return out;
  }
  pcl::registration::CorrespondenceEstimation<Signature, Signature> estimation;
  estimation.setInputSource(source_descriptors);
  estimation.setInputTarget(target_descriptors);
  pcl::Correspondences all, kept;
  estimation.determineCorrespondences(all);
  pcl::registration::CorrespondenceRejectorSampleConsensus<pcl::PointXYZ> rejector;
  rejector.setInputSource(source_keypoints);
  rejector.setInputTarget(target_keypoints);
  rejector.setInlierThreshold(0.05);
  rejector.setMaximumIterations(1000);
  rejector.setRefineModel(false);
  rejector.getRemainingCorrespondences(all, kept);
  out.inliers = static_cast<int>(kept.size());
  if (kept.size() < 3)
  {
    out.note = "fewer than 3 correspondences survive RANSAC";
    return out;
  }
  pcl::registration::TransformationEstimationSVD<pcl::PointXYZ, pcl::PointXYZ> svd;
  Eigen::Matrix4f M;
  svd.estimateRigidTransformation(*source_keypoints, *target_keypoints, kept, M);
  out.T = toIsometry(M.cast<double>());
  out.converged = M.allFinite();
  return out;
}

Outcome pclRecipe(const Pair& pair, double voxel, DescriptorType descriptor)
{
  const CloudNormal::Ptr& target = pair.target->at(voxel);
  const CloudNormal::Ptr& source = pair.source->at(voxel);
  const bool histogram = descriptor != DescriptorType::Narf;
  const auto start = Clock::now();
  PclFrame t = pclNarfFrame(*target, voxel, histogram);
  PclFrame s = pclNarfFrame(*source, voxel, histogram);
  Outcome out;
  switch (descriptor)
  {
    case DescriptorType::Fpfh:
      out = pclMatch<pcl::FPFHSignature33>(t.keypoints, pclHistograms<pcl::FPFHSignature33>(t, voxel), s.keypoints,
                                           pclHistograms<pcl::FPFHSignature33>(s, voxel));
      break;
    case DescriptorType::Pfh:
      out = pclMatch<pcl::PFHSignature125>(t.keypoints, pclHistograms<pcl::PFHSignature125>(t, voxel), s.keypoints,
                                           pclHistograms<pcl::PFHSignature125>(s, voxel));
      break;
    case DescriptorType::Narf:
    {
      auto td = pclNarfDescriptors(t);
      auto sd = pclNarfDescriptors(s);
      out = pclMatch<pcl::Narf36>(t.keypoints, td, s.keypoints, sd);
      break;
    }
  }
  out.ms = millisecondsSince(start);
  return out;
}

// -- PCL's SampleConsensusPrerejective with the settings of PCL's alignment_prerejective tutorial but
// for the iterations (each validates on every keypoint: its 50000 take half a minute on a frame), on
// PCL's FPFH at the keypoints of a uniform grid as coarse as ours.
constexpr int kPrerejectiveIterations = 10000;
constexpr double kPrerejectiveKeypointVoxels = 5.0;

Outcome pclPrerejective(const Pair& pair, double voxel)
{
  using PN = pcl::PointNormal;
  const auto start = Clock::now();
  const auto prepare = [voxel](const CloudNormal& prepared, pcl::PointCloud<PN>::Ptr* keypoints,
                               pcl::PointCloud<pcl::FPFHSignature33>::Ptr* features) {
    pcl::PointCloud<PN>::Ptr cloud(new pcl::PointCloud<PN>);
    pcl::copyPointCloud(prepared, *cloud);
    pcl::NormalEstimationOMP<PN, PN> normals;
    normals.setInputCloud(cloud);
    normals.setRadiusSearch(3.0 * voxel);
    normals.setNumberOfThreads(2);
    normals.compute(*cloud);
    pcl::UniformSampling<PN> sampling;
    sampling.setInputCloud(cloud);
    sampling.setRadiusSearch(kPrerejectiveKeypointVoxels * voxel);
    keypoints->reset(new pcl::PointCloud<PN>);
    sampling.filter(**keypoints);
    pcl::FPFHEstimationOMP<PN, PN, pcl::FPFHSignature33> fpfh;
    fpfh.setInputCloud(*keypoints);
    fpfh.setSearchSurface(cloud);
    fpfh.setInputNormals(cloud);
    fpfh.setRadiusSearch(5.0 * voxel);
    fpfh.setNumberOfThreads(2);
    features->reset(new pcl::PointCloud<pcl::FPFHSignature33>);
    fpfh.compute(**features);
    // Drop keypoints whose histogram is NaN.
    pcl::PointCloud<PN>::Ptr kept(new pcl::PointCloud<PN>);
    pcl::PointCloud<pcl::FPFHSignature33>::Ptr kept_features(new pcl::PointCloud<pcl::FPFHSignature33>);
    for (size_t i = 0; i < (*features)->size(); ++i)
      if (std::isfinite((**features)[i].histogram[0]) && std::isfinite((**keypoints)[i].normal_x))
      {
        kept->push_back((**keypoints)[i]);
        kept_features->push_back((**features)[i]);
      }
    *keypoints = kept;
    *features = kept_features;
  };
  pcl::PointCloud<PN>::Ptr target_keypoints, source_keypoints;
  pcl::PointCloud<pcl::FPFHSignature33>::Ptr target_features, source_features;
  prepare(*pair.target->at(voxel), &target_keypoints, &target_features);
  prepare(*pair.source->at(voxel), &source_keypoints, &source_features);
  Outcome out;
  if (target_keypoints->size() < 3 || source_keypoints->size() < 3)
  {
    out.ms = millisecondsSince(start);
    out.note = "fewer than 3 keypoints";
    return out;
  }
  pcl::SampleConsensusPrerejective<PN, PN, pcl::FPFHSignature33> align;
  align.setInputSource(source_keypoints);
  align.setSourceFeatures(source_features);
  align.setInputTarget(target_keypoints);
  align.setTargetFeatures(target_features);
  align.setMaximumIterations(kPrerejectiveIterations);
  align.setNumberOfSamples(3);
  align.setCorrespondenceRandomness(5);
  align.setSimilarityThreshold(0.9f);
  align.setMaxCorrespondenceDistance(2.5 * voxel);
  align.setInlierFraction(0.25f);
  // Its samples come from std::rand.
  std::srand(42);
  pcl::PointCloud<PN> aligned;
  align.align(aligned);
  out.ms = millisecondsSince(start);
  out.converged = align.hasConverged();
  out.inliers = static_cast<int>(align.getInliers().size());
  if (out.converged) out.T = toIsometry(align.getFinalTransformation().cast<double>());
  else out.note = "did not converge";
  return out;
}

#ifdef KINECT_MAPPING_HAVE_OPEN3D
// -- Open3D's global registration recipe (its tutorial's settings) at three times our voxel (its
// RANSAC validates on every point: at our voxel a frame takes several seconds): normals over 2 voxels,
// FPFH over 5, RANSAC with a mutual filter and edge-length and distance checkers at 1.5 voxels.
constexpr double kOpen3dVoxelFactor = 3.0;

Outcome open3dRansac(const Pair& pair, double voxel)
{
  namespace o3r = open3d::pipelines::registration;
  const double v = kOpen3dVoxelFactor * voxel;
  const auto toOpen3d = [](const CloudNormal& cloud) {
    auto out = std::make_shared<open3d::geometry::PointCloud>();
    for (const auto& p : cloud) out->points_.emplace_back(p.getVector3fMap().cast<double>());
    return out;
  };
  const auto target_full = toOpen3d(*pair.target->at(voxel));
  const auto source_full = toOpen3d(*pair.source->at(voxel));
  const auto start = Clock::now();
  const auto target = target_full->VoxelDownSample(v);
  const auto source = source_full->VoxelDownSample(v);
  for (const auto& cloud : {target, source})
  {
    cloud->EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(2.0 * v, 30));
    cloud->OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());
  }
  const auto target_fpfh = o3r::ComputeFPFHFeature(*target, open3d::geometry::KDTreeSearchParamHybrid(5.0 * v, 100));
  const auto source_fpfh = o3r::ComputeFPFHFeature(*source, open3d::geometry::KDTreeSearchParamHybrid(5.0 * v, 100));
  const double distance = 1.5 * v;
  const o3r::CorrespondenceCheckerBasedOnEdgeLength edge_length(0.9);
  const o3r::CorrespondenceCheckerBasedOnDistance close_enough(distance);
  open3d::utility::random::Seed(42);
  const o3r::RegistrationResult result = o3r::RegistrationRANSACBasedOnFeatureMatching(
      *source, *target, *source_fpfh, *target_fpfh, true, distance, o3r::TransformationEstimationPointToPoint(false),
      3, {edge_length, close_enough}, o3r::RANSACConvergenceCriteria(100000, 0.999));
  Outcome out;
  out.ms = millisecondsSince(start);
  out.T = toIsometry(result.transformation_);
  out.inliers = static_cast<int>(result.correspondence_set_.size());
  out.converged = result.fitness_ > 0.0;
  return out;
}
#endif

// The reference motion of a pair without ground truth: our ICP from each estimate (and the identity);
// the converged run with the highest fitness wins.
Isometry referenceFor(const Pair& pair, const std::vector<Isometry>& estimates)
{
  const CloudNormal::Ptr& target = pair.target->at(kMainVoxel);
  const CloudNormal::Ptr& source = pair.source->at(kMainVoxel);
  const IcpTarget prepared(target, IcpSettings());
  std::vector<Isometry> starts = estimates;
  starts.push_back(Isometry::Identity());
  double best = -1.0;
  Isometry reference = Isometry::Identity();
  for (const Isometry& start : starts)
  {
    const RegistrationResult r = alignIcp(prepared, *source, start, IcpSettings());
    if (r.converged && !r.degenerate && r.fitness > best) best = r.fitness, reference = r.T_target_source;
  }
  return reference;
}

// ---- Records, tables --------------------------------------------------------------------------

struct Record
{
  double ms = 0.0;
  int inliers = 0;
  double rotation_deg = std::nan("");
  double translation_m = std::nan("");
  bool success = false;
};

Record score(const Outcome& o, const Isometry& truth)
{
  Record r;
  r.ms = o.ms;
  r.inliers = o.inliers;
  r.rotation_deg = rotationErrorDeg(o.T, truth);
  r.translation_m = translationError(o.T, truth);
  r.success = o.converged && r.rotation_deg < kSuccessDeg && r.translation_m < kSuccessMetres;
  return r;
}

struct Summary
{
  std::vector<Record> records;
  std::vector<double> column(double Record::*field) const
  {
    std::vector<double> v;
    for (const auto& r : records) v.push_back(r.*field);
    return v;
  }
  std::vector<double> inliers() const
  {
    std::vector<double> v;
    for (const auto& r : records) v.push_back(r.inliers);
    return v;
  }
  int successes() const
  {
    int n = 0;
    for (const auto& r : records) n += r.success ? 1 : 0;
    return n;
  }
  std::string successText() const
  {
    return std::to_string(successes()) + "/" + std::to_string(records.size()) +
           (records.empty() ? "" : " (" + format("%.0f", 100.0 * successes() / records.size()) + " %)");
  }
};

struct PaperTable
{
  const char* title;
  DescriptorType descriptor;
  const PaperRow* paper;
};

struct Options
{
  std::string data = "../shared/data";
  std::string out;
  bool quick = false;
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(kUsage,
              {Flag::text("--data", "DIR", "the real captures (default: ../shared/data)", &options.data),
               Flag::text("--out", "FILE.md", "also write the markdown there", &options.out),
               Flag::toggle("--quick", "fewer pairs and frames (a smoke run)", &options.quick)},
              "", 17)
      .parse(argc, argv);
  return options;
}

// ---- Section 1: the paper's tables ----------------------------------------------------------------

void paperTables(std::ostringstream& md, const PairSet& real, const Options& options)
{
  // The PCL recipe at 5 mm takes seconds per pair: fewer pairs there.
  const std::map<double, int> pcl_pairs = {{0.005, options.quick ? 1 : 2}, {0.007, options.quick ? 1 : 3},
                                           {0.01, options.quick ? 2 : 6}};
  const int our_pairs = std::min<int>(real.pairs.size(), options.quick ? 3 : 12);
  const PaperTable tables[] = {{"Table 1: NARF descriptor", DescriptorType::Narf, kPaperNarf},
                               {"Table 2: PFH descriptor", DescriptorType::Pfh, kPaperPfh},
                               {"Table 3: FPFH descriptor", DescriptorType::Fpfh, kPaperFpfh}};
  // Pairs spread over the set's frames: every `stride`-th.
  const auto pick = [&](int count) {
    std::vector<const Pair*> chosen;
    chosen.reserve(count);
    const double stride = static_cast<double>(real.pairs.size()) / count;
    for (int i = 0; i < count; ++i) chosen.push_back(&real.pairs[static_cast<size_t>(i * stride)]);
    return chosen;
  };

  md << "\n## 1. The paper's Tables 1–3, reproduced and beaten\n\n"
     << "Pairs: the real known-motion pairs (section 2's first set); ours on " << our_pairs
     << " of them, the paper's PCL recipe on " << pcl_pairs.at(0.01) << " at 10 mm, " << pcl_pairs.at(0.007)
     << " at 7 mm and only " << pcl_pairs.at(0.005)
     << " at 5 mm (it is slow there), each set spread over the frames. Time: wall clock per pair from the "
        "downsampled clouds with normals to the transform (both frames' keypoints and descriptors, matching, "
        "RANSAC, fit), median over the pairs. Correspondences: those that survive RANSAC, median. Success: "
        "rotation error < "
     << kSuccessDeg << "° and translation error < " << kSuccessMetres * 100 << " cm.\n\n"
     << "- **ours** (default settings, every radius derived from the voxel size): uniform keypoints every 5 "
        "voxels (the grid coarsened to at most 4000 per frame; PFH 2000, NARF 1500), FPFH / PFH over 15 voxels "
        "from the cloud averaged over 3-voxel cubes with normals refitted over 7.5 voxels, NARF over 20 voxels "
        "on the range image; mutual + ratio-test matching by exhaustive search; RANSAC with an edge-length "
        "pre-check, Umeyama on the inliers, then ICP on the keypoints themselves; 2 threads.\n"
     << "- **PCL recipe** (the paper's pipeline; PCL defaults where the paper gives no value): "
        "`pcl::NarfKeypoint` on a `pcl::RangeImagePlanar` of the downsampled cloud (support size "
     << kNarfSupportSize
     << " m), `pcl::PFHEstimation` / `pcl::FPFHEstimation` (radius 5 voxels, normals from "
        "`pcl::NormalEstimationOMP` over 3 voxels) or `pcl::NarfDescriptor` (support "
     << kNarfSupportSize
     << " m, rotation invariant), `pcl::registration::CorrespondenceEstimation`, "
        "`pcl::registration::CorrespondenceRejectorSampleConsensus` (5 cm, 1000 iterations), "
        "`pcl::registration::TransformationEstimationSVD`; single-threaded but for the normals.\n"
     << "- **paper**: the published figures (its own library scenes, its own machine).\n";

  for (const PaperTable& table : tables)
  {
    md << "\n### " << table.title << "\n\n"
       << "| voxel grid (m) | ours time (s) | ours correspondences | ours success | PCL recipe time (s) | PCL recipe "
          "correspondences | PCL recipe success | paper time (s) | paper correspondences |\n"
       << "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (int v = 0; v < 3; ++v)
    {
      const double voxel = kVoxels[v];
      Summary mine, theirs;
      for (const Pair* pair : pick(our_pairs))
      {
        mine.records.push_back(score(ours(*pair, voxel, table.descriptor), pair->truth));
        std::fprintf(stderr, "  table %-4s %.3f ours  %-50s %8.1f ms %4d inliers\n", toString(table.descriptor).c_str(),
                     voxel, pair->name.c_str(), mine.records.back().ms, mine.records.back().inliers);
      }
      for (const Pair* pair : pick(pcl_pairs.at(voxel)))
      {
        theirs.records.push_back(score(pclRecipe(*pair, voxel, table.descriptor), pair->truth));
        std::fprintf(stderr, "  table %-4s %.3f pcl   %-50s %8.1f ms %4d inliers\n", toString(table.descriptor).c_str(),
                     voxel, pair->name.c_str(), theirs.records.back().ms, theirs.records.back().inliers);
      }
      md << "| " << format("%.3f", voxel) << " | " << format("%.3f", median(mine.column(&Record::ms)) / 1000.0) << " | "
         << format("%.0f", median(mine.inliers())) << " | " << mine.successText() << " | "
         << format("%.2f", median(theirs.column(&Record::ms)) / 1000.0) << " | "
         << format("%.0f", median(theirs.inliers())) << " | " << theirs.successText() << " | "
         << format("%.2f", table.paper[v].seconds) << " | " << table.paper[v].correspondences << " |\n";
    }
  }
}

// ---- Section 0: the cost of our FPFH pipeline on 640x480 room frames --------------------------------

double cpuMilliseconds()
{
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

void timingSection(std::ostringstream& md, const std::vector<PairSet>& sets, const Options& options)
{
  const int repeats = options.quick ? 1 : 3;
  std::vector<double> points, keypoints, features_ms, align_ms, pair_ms, pair_cpu_ms, inliers;
  int pairs = 0;
  for (const PairSet& set : sets)
    for (const Pair& pair : set.pairs)
    {
      if (pair.name.rfind("pairwise", 0) != 0) continue;
      ++pairs;
      const CloudNormal::Ptr& target = pair.target->at(kMainVoxel);
      const CloudNormal::Ptr& source = pair.source->at(kMainVoxel);
      struct Run
      {
        double features = 0.0, align = 0.0, total = std::numeric_limits<double>::infinity(), cpu = 0.0;
        size_t keypoints = 0;
        int inliers = 0;
      } best;
      for (int r = 0; r < repeats; ++r)
      {
        const double cpu_start = cpuMilliseconds();
        const auto start = Clock::now();
        const FeatureSet tf = computeFeatures(*target, FeatureSettings());
        const FeatureSet sf = computeFeatures(*source, FeatureSettings());
        const double features = millisecondsSince(start);
        const RegistrationResult result = alignFeatures(tf, sf, FbrSettings());
        const double total = millisecondsSince(start);
        if (total < best.total)
          best = {0.5 * features, total - features, total, cpuMilliseconds() - cpu_start,
                  (tf.keypoints.size() + sf.keypoints.size()) / 2, result.inliers};
      }
      points.push_back(0.5 * (target->size() + source->size()));
      keypoints.push_back(best.keypoints);
      features_ms.push_back(best.features);
      align_ms.push_back(best.align);
      pair_ms.push_back(best.total);
      pair_cpu_ms.push_back(best.cpu);
      inliers.push_back(best.inliers);
      std::fprintf(stderr, "  timing %-50s %8.1f ms\n", pair.name.c_str(), pair_ms.back());
    }
  md << "\n## 0. Our FPFH pipeline on 640x480 room frames at 1 cm\n\n"
     << "The " << pairs
     << " pairs of pcl/pairwise captures among the pairs below (known motion and consecutive), default settings, "
     << "each pair run " << repeats
     << " times and the fastest kept (other processes share the 2 cores). Keypoints to transform: both frames' "
        "features, then the matching, RANSAC and fits. In the odometry a frame's features are computed once, so "
        "a frame costs one features step plus one alignment.\n\n"
     << "| | median | max |\n|---|---:|---:|\n"
     << "| points per frame (after the 1 cm voxel grid) | " << format("%.0f", median(points)) << " | "
     << format("%.0f", percentile(points, 1.0)) << " |\n"
     << "| keypoints per frame | " << format("%.0f", median(keypoints)) << " | "
     << format("%.0f", percentile(keypoints, 1.0)) << " |\n"
     << "| features per frame (ms) | " << format("%.1f", median(features_ms)) << " | "
     << format("%.1f", percentile(features_ms, 1.0)) << " |\n"
     << "| matching + RANSAC + fits (ms) | " << format("%.1f", median(align_ms)) << " | "
     << format("%.1f", percentile(align_ms, 1.0)) << " |\n"
     << "| **per pair, keypoints to transform (ms)** | **" << format("%.1f", median(pair_ms)) << "** | **"
     << format("%.1f", percentile(pair_ms, 1.0)) << "** |\n"
     << "| CPU time per pair, both threads (ms) | " << format("%.1f", median(pair_cpu_ms)) << " | "
     << format("%.1f", percentile(pair_cpu_ms, 1.0)) << " |\n"
     << "| per odometry frame: features + alignment (ms) | "
     << format("%.1f", median(features_ms) + median(align_ms)) << " | – |\n"
     << "| RANSAC inliers | " << format("%.0f", median(inliers)) << " | min " << format("%.0f", percentile(inliers, 0.0))
     << " |\n";
}

// ---- Section 2: accuracy per method ---------------------------------------------------------------

struct Method
{
  std::string name;
  std::function<Outcome(const Pair&)> run;
  // Skipped on sets where it costs too much for what it shows.
  bool on_consecutive = true;
};

std::vector<Method> methods()
{
  std::vector<Method> all = {
      {"ours FPFH", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Fpfh); }},
      {"ours PFH", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Pfh); }},
      {"ours NARF", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Narf); }},
      {"ours FPFH + our ICP (fbr_icp)", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Fpfh, true); }},
      {"PCL recipe FPFH (NARF keypoints)",
       [](const Pair& p) { return pclRecipe(p, kMainVoxel, DescriptorType::Fpfh); }},
      {"pcl::SampleConsensusPrerejective", [](const Pair& p) { return pclPrerejective(p, kMainVoxel); }},
  };
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  all.push_back({"Open3D FPFH + RANSAC", [](const Pair& p) { return open3dRansac(p, kMainVoxel); }});
#endif
  return all;
}

void accuracyTables(std::ostringstream& md, std::vector<PairSet>& sets)
{
  const std::vector<Method> all = methods();
  md << "\n## 2. Accuracy per method (voxel 1 cm)\n\n"
     << "Every method registers the same pairs from the identity. Success: rotation error < " << kSuccessDeg
     << "° and translation error < " << kSuccessMetres * 100
     << " cm (and the method reports a result). Time: wall clock per pair, median; correspondences: what the "
        "method keeps as inliers, median.\n\n"
     << "- **ours FPFH / PFH / NARF**: as in section 1; **+ our ICP**: the FPFH result refined by our "
        "point-to-plane ICP (the odometry's fbr_icp), time included.\n"
     << "- **PCL recipe FPFH**: the paper's pipeline as in section 1.\n"
     << "- **pcl::SampleConsensusPrerejective**: PCL's alignment_prerejective tutorial settings (3 samples, "
        "correspondence randomness 5, similarity 0.9, inlier fraction 0.25, max correspondence distance 2.5 "
        "voxels) but "
     << kPrerejectiveIterations
     << " iterations instead of 50000 (each validates the sample on every keypoint), on `pcl::FPFHEstimationOMP` "
        "(radius 5 voxels, normals over 3) at `pcl::UniformSampling` keypoints every "
     << kPrerejectiveKeypointVoxels << " voxels (our grid before its cap).\n"
#ifdef KINECT_MAPPING_HAVE_OPEN3D
     << "- **Open3D FPFH + RANSAC**: `open3d::pipelines::registration::RegistrationRANSACBasedOnFeatureMatching` "
        "with its global-registration tutorial's settings at its own voxel of "
     << kOpen3dVoxelFactor
     << " × ours (voxel-downsampled from our cloud): normals over 2 voxels, `ComputeFPFHFeature` over 5 "
        "(at most 100 neighbours), mutual filter, edge-length (0.9) and distance (1.5 voxels) checkers, at most "
        "100000 iterations, confidence 0.999; Open3D's OpenMP threads.\n"
#else
     << "- Open3D: not built (Open3D was not found when configuring).\n"
#endif
     ;
  std::map<std::string, Summary> overall_real;
  for (PairSet& set : sets)
  {
    std::map<std::string, Summary> by_method;
    for (Pair& pair : set.pairs)
    {
      std::vector<Outcome> outcomes;
      for (const Method& method : all)
      {
        if (!pair.has_truth && !method.on_consecutive)
        {
          outcomes.emplace_back();
          continue;
        }
        outcomes.push_back(method.run(pair));
        std::fprintf(stderr, "  %-20s %-50s %-34s %8.1f ms %5d inliers %s\n", set.name.c_str(), pair.name.c_str(),
                     method.name.c_str(), outcomes.back().ms, outcomes.back().inliers, outcomes.back().note.c_str());
      }
      if (!pair.has_truth)
      {
        std::vector<Isometry> estimates;
        for (const Outcome& o : outcomes)
          if (o.converged) estimates.push_back(o.T);
        pair.truth = referenceFor(pair, estimates);
      }
      for (size_t m = 0; m < all.size(); ++m)
      {
        const Record r = score(outcomes[m], pair.truth);
        by_method[all[m].name].records.push_back(r);
        if (set.real) overall_real[all[m].name].records.push_back(r);
      }
    }
    md << "\n### " << set.name << "\n\n" << set.description << ". " << set.pairs.size() << " pairs.\n\n";
    md << "| method | median ms | median rot. error (°) | median transl. error (cm) | p90 rot. (°) "
          "| p90 transl. (cm) | success | median correspondences |\n|---|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const Method& method : all)
    {
      const Summary& s = by_method[method.name];
      std::vector<double> cm = s.column(&Record::translation_m);
      for (double& v : cm) v *= 100.0;
      md << "| " << method.name << " | " << format("%.0f", median(s.column(&Record::ms))) << " | "
         << format("%.2f", median(s.column(&Record::rotation_deg))) << " | " << format("%.2f", median(cm)) << " | "
         << format("%.2f", percentile(s.column(&Record::rotation_deg), 0.9)) << " | "
         << format("%.2f", percentile(cm, 0.9)) << " | " << s.successText() << " | "
         << format("%.0f", median(s.inliers())) << " |\n";
    }
  }
  md << "\n### all real pairs\n\n| method | median ms | success | median correspondences |\n|---|---:|---:|---:|\n";
  for (const Method& method : all)
  {
    const Summary& s = overall_real[method.name];
    md << "| " << method.name << " | " << format("%.0f", median(s.column(&Record::ms))) << " | " << s.successText()
       << " | " << format("%.0f", median(s.inliers())) << " |\n";
  }
}

// ---- Section 3: a simulated sequence at a fifth of its frames ---------------------------------------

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
    down.leaf_size = kMainVoxel;
    OdometryFrame frame;
    frame.stamp = index / 30.0;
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
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("bench_fbr", argc, argv, parseOptions, &options)) return 2;
  try
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const auto run_start = Clock::now();
    std::fprintf(stderr, "bench_fbr: preparing pairs\n");
    SimulatedFrames sim;
    std::vector<PairSet> sets;
    sets.push_back(knownMotionPairs(realFrames(options.data), options.quick ? 1 : 2));
    sets.push_back(consecutivePairs(options.data));
    sets.push_back(milkPairs(options.data, options.quick ? 2 : 4));
    sets.push_back(simulatedPairs(sim, 15, options.quick ? 2 : 6));

    std::ostringstream md;
    md << "# Feature-based registration benchmark\n\n"
       << "`rosrun kinect_mapping bench_fbr" << (options.quick ? " --quick" : "") << "` on "
       << std::thread::hardware_concurrency() << " hardware threads (OMP_WAIT_POLICY="
       << (std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "unset")
       << "); other processes may load the machine, so times are indicative. Clouds: the chain's path for "
          "camera frames (organized normals, then the voxel grid), a voxel grid and neighbour-search normals for "
          "the milk clouds; preparing them is not timed.\n";
    timingSection(md, sets, options);
    paperTables(md, sets.front(), options);
    accuracyTables(md, sets);
    sequenceSection(md, sim, options);
    md << "\nTotal benchmark run time: " << format("%.0f", millisecondsSince(run_start) / 1000.0) << " s.\n";

    const std::string text = md.str();
    std::fputs(text.c_str(), stdout);
    if (!options.out.empty())
    {
      std::ofstream out(options.out);
      out << text;
      if (!out) throw std::runtime_error(options.out + ": cannot write");
    }
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "bench_fbr: %s\n", error.what());
    return 1;
  }
}
