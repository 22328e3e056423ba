#include <kinect_mapping/features.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include <omp.h>

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/narf.h>
#include <pcl/features/pfh.h>
#include <pcl/features/range_image_border_extractor.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/keypoints/narf_keypoint.h>
#include <pcl/range_image/range_image_planar.h>
#include <pcl/search/kdtree.h>

namespace kinect_mapping
{
namespace
{
using Tree = pcl::search::KdTree<PointNormal>;

constexpr int kNarfDescriptorSize = 36;

bool finitePoint(const PointNormal& p)
{
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.normal_x) &&
         std::isfinite(p.normal_y) && std::isfinite(p.normal_z);
}

/// Maps 3D positions to the index of the nearest cloud point, dropping positions with none within
/// `max_distance` and keeping each cloud point once.
pcl::Indices nearestIndices(const Tree& tree, const CloudNormal& cloud, const std::vector<Eigen::Vector3f>& positions,
                            double max_distance)
{
  pcl::Indices indices;
  indices.reserve(positions.size());
  std::vector<char> taken(cloud.size(), 0);
  pcl::Indices nn(1);
  std::vector<float> sq(1);
  PointNormal query;
  for (const auto& p : positions)
  {
    query.getVector3fMap() = p;
    if (tree.nearestKSearch(query, 1, nn, sq) < 1 || sq[0] > max_distance * max_distance) continue;
    if (taken[nn[0]]) continue;
    taken[nn[0]] = 1;
    indices.push_back(nn[0]);
  }
  return indices;
}

/// A range image of the cloud through a pinhole camera at the origin, rescaled so one pixel spans
/// about one voxel at the near end (10th percentile) of the cloud's depths: finer pixels would leave
/// holes between downsampled points, and NARF reads every hole as a border.
std::unique_ptr<pcl::RangeImagePlanar> makeRangeImage(const CloudNormal& cloud, const FeatureSettings& settings)
{
  std::vector<float> depths;
  depths.reserve(cloud.size());
  for (const auto& p : cloud)
    if (p.z > 0.0f) depths.push_back(p.z);
  if (depths.empty() || !settings.intrinsics.valid()) return nullptr;
  const std::size_t near = depths.size() / 10;
  std::nth_element(depths.begin(), depths.begin() + near, depths.end());
  const double near_depth = depths[near];

  const CameraIntrinsics& k = settings.intrinsics;
  const double scale = std::min(1.0, near_depth / (settings.voxel_size * 0.5 * (k.fx + k.fy)));
  const int width = std::max(1, static_cast<int>(std::lround(k.width * scale)));
  const int height = std::max(1, static_cast<int>(std::lround(k.height * scale)));

  auto image = std::make_unique<pcl::RangeImagePlanar>();
  image->createFromPointCloudWithFixedSize(cloud, width, height, static_cast<float>((k.cx + 0.5) * scale - 0.5),
                                           static_cast<float>((k.cy + 0.5) * scale - 0.5),
                                           static_cast<float>(k.fx * scale), static_cast<float>(k.fy * scale),
                                           Eigen::Affine3f::Identity(), pcl::RangeImage::CAMERA_FRAME);
  // Unseen pixels are beyond the sensor's range (or cropped away): treating them as far makes the
  // outline of an object a border in a crop and in the full frame alike.
  image->setUnseenToMaxRange();
  return image;
}

pcl::Indices uniformKeypoints(const CloudNormal::ConstPtr& cloud, const Tree& tree, double radius)
{
  pcl::UniformSampling<PointNormal> sampling;
  sampling.setInputCloud(cloud);
  sampling.setRadiusSearch(radius);
  CloudNormal sampled;
  sampling.filter(sampled);
  std::vector<Eigen::Vector3f> positions;
  positions.reserve(sampled.size());
  for (const auto& p : sampled) positions.push_back(p.getVector3fMap());
  // UniformSampling keeps the original point nearest each cell centre but not its index.
  return nearestIndices(tree, *cloud, positions, 1e-4);
}

pcl::Indices issKeypoints(const CloudNormal::ConstPtr& cloud, const Tree::Ptr& tree, const FeatureSettings& settings,
                          double radius)
{
  pcl::ISSKeypoint3D<PointNormal, PointNormal, PointNormal> iss;
  iss.setInputCloud(cloud);
  iss.setNormals(cloud);
  iss.setSearchMethod(tree);
  iss.setSalientRadius(1.5 * radius);
  iss.setNonMaxRadius(radius);
  iss.setThreshold21(0.975);
  iss.setThreshold32(0.975);
  iss.setMinNeighbors(5);
  iss.setNumberOfThreads(static_cast<unsigned>(std::max(1, settings.num_threads)));
  CloudNormal keypoints;
  iss.compute(keypoints);
  const auto indices = iss.getKeypointsIndices();
  return indices ? indices->indices : pcl::Indices();
}

pcl::Indices narfKeypoints(const pcl::RangeImagePlanar& image, const CloudNormal& cloud, const Tree& tree,
                           const FeatureSettings& settings, double support_size)
{
  pcl::RangeImageBorderExtractor border_extractor;
  pcl::NarfKeypoint detector(&border_extractor);
  detector.setRangeImage(&image);
  detector.getParameters().support_size = static_cast<float>(support_size);
  detector.getParameters().max_no_of_threads = std::max(1, settings.num_threads);
  pcl::PointCloud<int> image_indices;
  detector.compute(image_indices);

  std::vector<Eigen::Vector3f> positions;
  positions.reserve(image_indices.size());
  for (int index : image_indices)
  {
    const auto& p = image[index];
    if (std::isfinite(p.range)) positions.push_back(p.getVector3fMap());
  }
  // Range image points sit on pixel rays, up to half a pixel (about half a voxel) off the cloud.
  return nearestIndices(tree, cloud, positions, 2.0 * settings.voxel_size);
}

template <typename Signature, int N>
void copyHistograms(const pcl::PointCloud<Signature>& signatures, const float (Signature::*histogram)[N],
                    FeatureSet::Descriptors* rows)
{
  rows->resize(static_cast<Eigen::Index>(signatures.size()), N);
  for (std::size_t i = 0; i < signatures.size(); ++i)
    for (int j = 0; j < N; ++j) (*rows)(static_cast<Eigen::Index>(i), j) = (signatures[i].*histogram)[j];
}

/// The points a histogram descriptor is built from, and their search tree.
struct Surface
{
  CloudNormal::ConstPtr cloud;
  Tree::Ptr tree;
};

/// Thins the cloud to about `spacing` for the descriptors' neighbourhoods: a histogram needs a few dozen
/// neighbours, not the hundreds a fine cloud has within a wide radius, and the pair features and
/// radius searches are what the descriptors cost.
Surface descriptorSurface(const CloudNormal::ConstPtr& cloud, const Tree::Ptr& tree, double spacing,
                          double voxel_size)
{
  if (!(spacing > 1.2 * voxel_size)) return {cloud, tree};
  pcl::UniformSampling<PointNormal> sampling;
  sampling.setInputCloud(cloud);
  sampling.setRadiusSearch(spacing);
  auto thinned = std::make_shared<CloudNormal>();
  sampling.filter(*thinned);
  auto thinned_tree = std::make_shared<Tree>(false);
  thinned_tree->setInputCloud(thinned);
  return {thinned, thinned_tree};
}

FeatureSet::Descriptors fpfhDescriptors(const CloudNormal::ConstPtr& cloud, const Surface& surface,
                                        const pcl::Indices& indices, const FeatureSettings& settings, double radius)
{
  pcl::FPFHEstimationOMP<PointNormal, PointNormal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(cloud);
  fpfh.setSearchSurface(surface.cloud);
  fpfh.setInputNormals(surface.cloud);
  const Tree::Ptr& tree = surface.tree;
  fpfh.setIndices(std::make_shared<pcl::Indices>(indices));
  fpfh.setSearchMethod(tree);
  fpfh.setRadiusSearch(radius);
  fpfh.setNumberOfThreads(static_cast<unsigned>(std::max(1, settings.num_threads)));
  pcl::PointCloud<pcl::FPFHSignature33> signatures;
  fpfh.compute(signatures);
  FeatureSet::Descriptors rows;
  copyHistograms(signatures, &pcl::FPFHSignature33::histogram, &rows);
  return rows;
}

/// PCL has no OpenMP PFH: one estimator per thread over a slice of the keypoints, all sharing the
/// kd-tree (searches are const) but each with its own pair-feature cache.
FeatureSet::Descriptors pfhDescriptors(const CloudNormal::ConstPtr& cloud, const Surface& surface,
                                       const pcl::Indices& indices, const FeatureSettings& settings, double radius)
{
  const Tree::Ptr& tree = surface.tree;
  const int threads = std::max(1, std::min<int>(settings.num_threads, static_cast<int>(indices.size())));
  FeatureSet::Descriptors rows(static_cast<Eigen::Index>(indices.size()), 125);
#pragma omp parallel for num_threads(threads) schedule(static, 1)
  for (int t = 0; t < threads; ++t)
  {
    const std::size_t begin = indices.size() * t / threads;
    const std::size_t end = indices.size() * (t + 1) / threads;
    if (begin == end) continue;
    pcl::PFHEstimation<PointNormal, PointNormal, pcl::PFHSignature125> pfh;
    pfh.setInputCloud(cloud);
    pfh.setSearchSurface(surface.cloud);
    pfh.setInputNormals(surface.cloud);
    pfh.setIndices(std::make_shared<pcl::Indices>(indices.begin() + begin, indices.begin() + end));
    pfh.setSearchMethod(tree);
    pfh.setRadiusSearch(radius);
    pcl::PointCloud<pcl::PFHSignature125> signatures;
    pfh.compute(signatures);
    for (std::size_t i = 0; i < signatures.size(); ++i)
      for (int j = 0; j < 125; ++j) rows(static_cast<Eigen::Index>(begin + i), j) = signatures[i].histogram[j];
  }
  return rows;
}

/// One row per dominant orientation of each keypoint's patch about its normal, `owner` naming the
/// keypoint of each row: with only the single best orientation, patches with two similar orientations
/// (the corner of a box) pick different ones in the two clouds and never match.
FeatureSet::Descriptors narfDescriptors(const pcl::RangeImagePlanar& image, const CloudNormal& cloud,
                                        const pcl::Indices& indices, const FeatureSettings& settings,
                                        double support_size, std::vector<int>* owner)
{
  const int n = static_cast<int>(indices.size());
  std::vector<std::vector<Eigen::VectorXf>> per_keypoint(indices.size());
#pragma omp parallel for num_threads(std::max(1, settings.num_threads)) schedule(dynamic, 16)
  for (int i = 0; i < n; ++i)
  {
    std::vector<pcl::Narf*> narfs;
    pcl::Narf::extractFromRangeImageAndAddToList(image, cloud[indices[i]].getVector3fMap(), kNarfDescriptorSize,
                                                 static_cast<float>(support_size), true, narfs);
    for (pcl::Narf* narf : narfs)
    {
      per_keypoint[i].push_back(Eigen::Map<const Eigen::VectorXf>(narf->getDescriptor(), kNarfDescriptorSize));
      delete narf;
    }
  }
  std::size_t total = 0;
  for (const auto& d : per_keypoint) total += d.size();
  FeatureSet::Descriptors rows(static_cast<Eigen::Index>(total), kNarfDescriptorSize);
  owner->clear();
  owner->reserve(total);
  for (int i = 0; i < n; ++i)
    for (const auto& d : per_keypoint[i])
    {
      rows.row(static_cast<Eigen::Index>(owner->size())) = d.transpose();
      owner->push_back(i);
    }
  return rows;
}
}  // namespace

bool parseKeypointType(const std::string& name, KeypointType* type)
{
  if (name == "narf") *type = KeypointType::Narf;
  else if (name == "iss") *type = KeypointType::Iss;
  else if (name == "uniform") *type = KeypointType::Uniform;
  else return false;
  return true;
}

bool parseDescriptorType(const std::string& name, DescriptorType* type)
{
  if (name == "fpfh") *type = DescriptorType::Fpfh;
  else if (name == "pfh") *type = DescriptorType::Pfh;
  else if (name == "narf") *type = DescriptorType::Narf;
  else return false;
  return true;
}

std::string toString(KeypointType type)
{
  switch (type)
  {
    case KeypointType::Narf: return "narf";
    case KeypointType::Iss: return "iss";
    case KeypointType::Uniform: return "uniform";
  }
  return "unknown";
}

std::string toString(DescriptorType type)
{
  switch (type)
  {
    case DescriptorType::Fpfh: return "fpfh";
    case DescriptorType::Pfh: return "pfh";
    case DescriptorType::Narf: return "narf";
  }
  return "unknown";
}

int descriptorSize(DescriptorType type)
{
  switch (type)
  {
    case DescriptorType::Fpfh: return 33;
    case DescriptorType::Pfh: return 125;
    case DescriptorType::Narf: return kNarfDescriptorSize;
  }
  return 0;
}

double keypointRadius(const FeatureSettings& settings)
{
  if (settings.keypoint_radius > 0.0) return settings.keypoint_radius;
  switch (settings.keypoint_type)
  {
    case KeypointType::Uniform: return 2.0 * settings.voxel_size;
    case KeypointType::Iss: return 3.0 * settings.voxel_size;
    case KeypointType::Narf: return 10.0 * settings.voxel_size;
  }
  return settings.voxel_size;
}

double descriptorRadius(const FeatureSettings& settings)
{
  if (settings.descriptor_radius > 0.0) return settings.descriptor_radius;
  switch (settings.descriptor_type)
  {
    case DescriptorType::Fpfh: return 5.0 * settings.voxel_size;
    case DescriptorType::Pfh: return 5.0 * settings.voxel_size;
    case DescriptorType::Narf: return 15.0 * settings.voxel_size;
  }
  return 5.0 * settings.voxel_size;
}

double descriptorSpacing(const FeatureSettings& settings)
{
  if (settings.descriptor_spacing > 0.0) return settings.descriptor_spacing;
  return settings.voxel_size;
}

FeatureSet computeFeatures(const CloudNormal& input, const FeatureSettings& settings)
{
  FeatureSet features;
  features.keypoint_type = settings.keypoint_type;
  features.descriptor_type = settings.descriptor_type;
  features.descriptors.resize(0, descriptorSize(settings.descriptor_type));
  if (input.empty() || !(settings.voxel_size > 0.0)) return features;

  auto cloud = std::make_shared<CloudNormal>();
  cloud->reserve(input.size());
  for (const auto& p : input)
    if (finitePoint(p)) cloud->push_back(p);
  if (cloud->size() < 3) return features;

  auto tree = std::make_shared<Tree>(false);
  tree->setInputCloud(cloud);

  std::unique_ptr<pcl::RangeImagePlanar> image;
  if (settings.keypoint_type == KeypointType::Narf || settings.descriptor_type == DescriptorType::Narf)
  {
    image = makeRangeImage(*cloud, settings);
    if (!image) return features;
  }

  const double keypoint_radius = keypointRadius(settings);
  pcl::Indices indices;
  switch (settings.keypoint_type)
  {
    case KeypointType::Uniform: indices = uniformKeypoints(cloud, *tree, keypoint_radius); break;
    case KeypointType::Iss: indices = issKeypoints(cloud, tree, settings, keypoint_radius); break;
    case KeypointType::Narf: indices = narfKeypoints(*image, *cloud, *tree, settings, keypoint_radius); break;
  }
  if (indices.empty()) return features;

  const double descriptor_radius = descriptorRadius(settings);
  FeatureSet::Descriptors rows;
  std::vector<int> owner;
  Surface surface;
  if (settings.descriptor_type != DescriptorType::Narf)
    surface = descriptorSurface(cloud, tree, descriptorSpacing(settings), settings.voxel_size);
  switch (settings.descriptor_type)
  {
    case DescriptorType::Fpfh: rows = fpfhDescriptors(cloud, surface, indices, settings, descriptor_radius); break;
    case DescriptorType::Pfh: rows = pfhDescriptors(cloud, surface, indices, settings, descriptor_radius); break;
    case DescriptorType::Narf: rows = narfDescriptors(*image, *cloud, indices, settings, descriptor_radius, &owner); break;
  }
  if (owner.empty())
  {
    owner.resize(static_cast<std::size_t>(rows.rows()));
    for (std::size_t i = 0; i < owner.size(); ++i) owner[i] = static_cast<int>(i);
  }

  // A keypoint with too few neighbours gets a NaN histogram; dropping it keeps every row usable.
  std::vector<Eigen::Index> keep;
  keep.reserve(indices.size());
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
    if (rows.row(i).allFinite() && rows.row(i).squaredNorm() > 0.0f) keep.push_back(i);

  features.keypoints.reserve(keep.size());
  features.descriptors.resize(static_cast<Eigen::Index>(keep.size()), rows.cols());
  for (std::size_t k = 0; k < keep.size(); ++k)
  {
    features.keypoints.push_back((*cloud)[indices[owner[keep[k]]]].getVector3fMap());
    features.descriptors.row(static_cast<Eigen::Index>(k)) = rows.row(keep[k]);
  }
  return features;
}
}  // namespace kinect_mapping
