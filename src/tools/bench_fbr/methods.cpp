#include "methods.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/common/transforms.h>
#include <pcl/conversions.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/narf_descriptor.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/pfh.h>
#include <pcl/features/range_image_border_extractor.h>
#include <pcl/filters/uniform_sampling.h>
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

#include <kinect_mapping/fbr.h>
#include <kinect_mapping/icp.h>

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
Outcome ours(const Pair& pair, double voxel, DescriptorType descriptor, bool refine_with_icp)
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
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
