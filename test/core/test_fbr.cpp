// Feature-based registration on real Kinect and range-scan data with a known answer.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <pcl/common/transforms.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/fbr.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/normals.h>

#include "../../src/core/descriptor_matching.h"
#include "test_data.h"

namespace km = kinect_mapping;
using km::test::dataPath;
using km::test::rotationErrorDeg;
using km::test::translationError;

namespace
{
constexpr double kVoxel = 0.01;

km::Cloud::Ptr loadCloud(const std::string& relative)
{
  auto cloud = std::make_shared<km::Cloud>();
  if (pcl::io::loadPCDFile(dataPath(relative), *cloud) != 0) return nullptr;
  return cloud;
}

km::Cloud::Ptr voxelize(const km::Cloud::ConstPtr& cloud, double leaf)
{
  pcl::VoxelGrid<km::Point> grid;
  grid.setInputCloud(cloud);
  grid.setLeafSize(leaf, leaf, leaf);
  auto out = std::make_shared<km::Cloud>();
  grid.filter(*out);
  return out;
}

km::CloudNormal::Ptr withNormals(const km::Cloud& cloud, const Eigen::Vector3f& viewpoint = Eigen::Vector3f::Zero())
{
  km::NormalSettings settings;
  return km::computeNormals(cloud, settings, viewpoint);
}

/// The milk carton turned by 30 degrees about an oblique axis through its centroid and moved by 20 cm:
/// it stays in front of the camera, so the range image of the moved model still shows it.
Eigen::Isometry3d milkMotion(const km::Cloud& model)
{
  Eigen::Vector4f centroid4 = Eigen::Vector4f::Zero();
  for (const auto& p : model) centroid4 += Eigen::Vector4f(p.x, p.y, p.z, 1.0f);
  const Eigen::Vector3d c = (centroid4.head<3>() / centroid4[3]).cast<double>();
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();
  const Eigen::Vector3d shift = Eigen::Vector3d(0.12, -0.08, 0.14).normalized() * 0.20;
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = Eigen::AngleAxisd(30.0 * M_PI / 180.0, axis).toRotationMatrix();
  M.translation() = c + shift - M.linear() * c;
  return M;
}

struct MilkFixture
{
  km::CloudNormal::Ptr scene;
  km::CloudNormal::Ptr model;
  /// The motion applied to the model; registration must return its inverse.
  Eigen::Isometry3d motion;
};

const MilkFixture& milk()
{
  static const MilkFixture fixture = [] {
    MilkFixture f;
    const auto scene = loadCloud("pcl/objects/milk_cartoon_all_small_clorox.pcd");
    const auto model = loadCloud("pcl/objects/milk.pcd");
    if (!scene || !model) return f;
    f.motion = milkMotion(*model);
    auto moved = std::make_shared<km::Cloud>();
    pcl::transformPointCloud(*model, *moved, f.motion.matrix().cast<float>());
    f.scene = withNormals(*voxelize(scene, kVoxel));
    f.model = withNormals(*voxelize(moved, kVoxel));
    return f;
  }();
  return fixture;
}

struct Outcome
{
  km::RegistrationResult result;
  double rotation_error_deg = 0.0;
  double translation_error = 0.0;
  double features_ms = 0.0;
  std::size_t target_keypoints = 0;
  std::size_t source_keypoints = 0;
};

/// Radii for a carton a few centimetres across at 1 cm: the defaults suit a room (15 cm histograms
/// would span the carton and the table around it alike). Every point is a keypoint: on an object this
/// small the sampling offsets of a coarser grid cost degrees.
km::FeatureSettings objectSettings(km::KeypointType keypoints, km::DescriptorType descriptors)
{
  km::FeatureSettings settings;
  settings.voxel_size = kVoxel;
  settings.keypoint_type = keypoints;
  settings.descriptor_type = descriptors;
  settings.keypoint_radius = kVoxel;
  settings.max_keypoints = 1 << 20;
  if (descriptors == km::DescriptorType::Narf)
  {
    settings.descriptor_radius = 0.15;
    return settings;
  }
  settings.descriptor_radius = 0.05;
  settings.descriptor_spacing = kVoxel;
  settings.normal_radius = 0.02;
  return settings;
}

/// `scene_radius` > 0 keeps only the scene within that distance of the carton's true place.
Outcome registerMilk(km::KeypointType keypoints, km::DescriptorType descriptors, double scene_radius = 0.0)
{
  const MilkFixture& f = milk();
  km::CloudNormal::Ptr scene = f.scene;
  if (scene_radius > 0.0)
  {
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    for (const auto& p : *f.model) centroid += p.getVector3fMap();
    centroid = f.motion.inverse().cast<float>() * (centroid / static_cast<float>(f.model->size()));
    scene = std::make_shared<km::CloudNormal>();
    for (const auto& p : *f.scene)
      if ((p.getVector3fMap() - centroid).norm() < scene_radius) scene->push_back(p);
  }
  const km::FeatureSettings settings = objectSettings(keypoints, descriptors);
  const auto start = std::chrono::steady_clock::now();
  const km::FeatureSet target = km::computeFeatures(*scene, settings);
  const km::FeatureSet source = km::computeFeatures(*f.model, settings);
  Outcome out;
  out.features_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  km::FbrSettings fbr;
  fbr.voxel_size = kVoxel;
  out.result = km::alignFeatures(target, source, fbr);
  out.target_keypoints = target.keypoints.size();
  out.source_keypoints = source.keypoints.size();
  const Eigen::Isometry3d truth = f.motion.inverse();
  out.rotation_error_deg = rotationErrorDeg(out.result.T_target_source, truth);
  out.translation_error = translationError(out.result.T_target_source, truth);
  std::printf("[milk %s/%s] keypoints %zu/%zu features %.1f ms align %.1f ms corr %.0f inliers %d rms %.4f "
              "iterations %d err %.2f deg %.3f m %s\n",
              km::toString(keypoints).c_str(), km::toString(descriptors).c_str(), out.target_keypoints,
              out.source_keypoints, out.features_ms, out.result.time_ms,
              out.result.fitness > 0 ? out.result.inliers / out.result.fitness : 0.0, out.result.inliers,
              out.result.rms, out.result.iterations, out.rotation_error_deg, out.translation_error,
              out.result.reason.c_str());
  return out;
}

void expectRecovered(const Outcome& out)
{
  EXPECT_TRUE(out.result.converged) << out.result.reason;
  EXPECT_TRUE(out.result.T_target_source.matrix().allFinite());
  EXPECT_LT(out.rotation_error_deg, 2.0);
  EXPECT_LT(out.translation_error, 0.03);
  EXPECT_GE(out.result.inliers, 10);
}

km::FeatureSet syntheticFeatures(int n, int dims, unsigned seed)
{
  km::FeatureSet set;
  std::srand(seed);
  for (int i = 0; i < n; ++i)
    set.keypoints.emplace_back(std::rand() % 1000 / 1000.0f, std::rand() % 1000 / 1000.0f,
                               1.0f + std::rand() % 1000 / 1000.0f);
  set.descriptors = km::FeatureSet::Descriptors::Random(n, dims).cwiseAbs();
  return set;
}

void expectFailure(const km::RegistrationResult& result)
{
  EXPECT_FALSE(result.converged);
  EXPECT_FALSE(result.reason.empty());
  EXPECT_TRUE(result.T_target_source.matrix().allFinite());
}
}  // namespace

TEST(Fbr, MilkFpfh)
{
  const MilkFixture& f = milk();
  ASSERT_TRUE(f.scene && f.model) << "missing " << dataPath("pcl/objects");
  // The whole table top at 1 cm, and the carton alone: a registration of an object in its scene.
  ASSERT_GT(f.scene->size(), 5000u);
  ASSERT_GT(f.model->size(), 300u);
  expectRecovered(registerMilk(km::KeypointType::Uniform, km::DescriptorType::Fpfh));
}

TEST(Fbr, MilkPfh)
{
  ASSERT_TRUE(milk().scene);
  // PFH costs O(k^2) per keypoint, seconds on the whole frame: the table top around the carton keeps
  // the test short and still holds the other objects.
  expectRecovered(registerMilk(km::KeypointType::Uniform, km::DescriptorType::Pfh, 0.4));
}

TEST(Fbr, MilkNarf)
{
  ASSERT_TRUE(milk().scene);
  expectRecovered(registerMilk(km::KeypointType::Uniform, km::DescriptorType::Narf));
}

TEST(Fbr, BunnyFpfh)
{
  auto bun0 = loadCloud("pcl/objects/bun0.pcd");
  auto bun4 = loadCloud("pcl/objects/bun4.pcd");
  ASSERT_TRUE(bun0 && bun4);
  std::ifstream gt_file(dataPath("pcl/objects/GT_bun0_to_bun4.txt"));
  Eigen::Matrix4d gt = Eigen::Matrix4d::Identity();
  std::string line;
  int row = 0;
  while (row < 4 && std::getline(gt_file, line))
  {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    for (int c = 0; c < 4; ++c) in >> gt(row, c);
    ++row;
  }
  ASSERT_EQ(row, 4);
  const Eigen::Isometry3d truth(gt);

  // The scans come from a scanner on the +z side of the bunny.
  const Eigen::Vector3f viewpoint(0.0f, 0.0f, 1.0f);
  const auto target = withNormals(*bun4, viewpoint);
  const auto source = withNormals(*bun0, viewpoint);
  // The scans are sparse (about 7 mm between points): every point a keypoint, histograms over 2.5 cm,
  // whose 50 mm default (7x voxel) spans a third of the bunny and blurs every descriptor alike.
  km::FeatureSettings settings;
  settings.voxel_size = 0.007;
  settings.keypoint_radius = 0.005;
  settings.descriptor_radius = 0.025;
  // The scans are sparser than any thinning would make them.
  settings.descriptor_spacing = settings.voxel_size;
  km::FbrSettings fbr;
  fbr.voxel_size = settings.voxel_size;
  const km::FeatureSet tf = km::computeFeatures(*target, settings);
  const km::FeatureSet sf = km::computeFeatures(*source, settings);
  const km::RegistrationResult result = km::alignFeatures(tf, sf, fbr);
  const double rot = rotationErrorDeg(result.T_target_source, truth);
  const double trans = translationError(result.T_target_source, truth);
  std::printf("[bunny] keypoints %zu/%zu inliers %d rms %.4f time %.1f ms err %.2f deg %.3f m %s\n",
              tf.keypoints.size(), sf.keypoints.size(), result.inliers, result.rms, result.time_ms, rot, trans,
              result.reason.c_str());
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_LT(rot, 5.0);
  EXPECT_LT(trans, 0.02);
}

TEST(FbrBadInput, EmptyClouds)
{
  const km::CloudNormal empty;
  km::FeatureSettings settings;
  const km::FeatureSet a = km::computeFeatures(empty, settings);
  EXPECT_TRUE(a.empty());
  expectFailure(km::alignFeatures(a, a, km::FbrSettings()));
}

TEST(FbrBadInput, TooFewKeypoints)
{
  const km::FeatureSet few = syntheticFeatures(2, 33, 1);
  const km::FeatureSet many = syntheticFeatures(200, 33, 2);
  const auto result = km::alignFeatures(many, few, km::FbrSettings());
  expectFailure(result);
  EXPECT_NE(result.reason.find("keypoints"), std::string::npos) << result.reason;
}

TEST(FbrBadInput, ZeroDescriptors)
{
  km::FeatureSet a = syntheticFeatures(100, 33, 3);
  km::FeatureSet b = a;
  b.descriptors.resize(0, 33);
  const auto result = km::alignFeatures(a, b, km::FbrSettings());
  expectFailure(result);
  EXPECT_NE(result.reason.find("descriptors"), std::string::npos) << result.reason;
}

TEST(FbrBadInput, MismatchedDescriptors)
{
  const km::FeatureSet a = syntheticFeatures(100, 33, 4);
  km::FeatureSet b = syntheticFeatures(100, 125, 5);
  expectFailure(km::alignFeatures(a, b, km::FbrSettings()));
  b = a;
  b.descriptor_type = km::DescriptorType::Narf;
  expectFailure(km::alignFeatures(a, b, km::FbrSettings()));
  b = a;
  b.keypoints.pop_back();
  expectFailure(km::alignFeatures(a, b, km::FbrSettings()));
}

TEST(FbrBadInput, AllCorrespondencesRejected)
{
  // Every target descriptor alike: no nearest neighbour is distinctly nearer than the second.
  km::FeatureSet target = syntheticFeatures(100, 33, 6);
  target.descriptors.setConstant(1.0f);
  const km::FeatureSet source = syntheticFeatures(100, 33, 7);
  const auto result = km::alignFeatures(target, source, km::FbrSettings());
  expectFailure(result);
  EXPECT_NE(result.reason.find("rejected"), std::string::npos) << result.reason;
}

TEST(FbrBadInput, TinyCloudGivesTooFewKeypoints)
{
  // Four points: no neighbourhood is large enough for a histogram, so there is nothing to match.
  km::CloudNormal tiny;
  for (int i = 0; i < 4; ++i)
  {
    km::PointNormal p;
    p.getVector3fMap() = Eigen::Vector3f(0.01f * i, 0.0f, 1.0f);
    p.getNormalVector3fMap() = Eigen::Vector3f(0.0f, 0.0f, -1.0f);
    tiny.push_back(p);
  }
  const km::FeatureSet features = km::computeFeatures(tiny, km::FeatureSettings());
  EXPECT_TRUE(features.empty());
  const auto result = km::alignFeatures(features, features, km::FbrSettings());
  expectFailure(result);
  EXPECT_NE(result.reason.find("keypoints"), std::string::npos) << result.reason;
}

TEST(FbrBadInput, FlatWallHasNoDistinctCorrespondence)
{
  // A plane: every histogram alike, so the ratio test rejects every correspondence.
  km::CloudNormal wall;
  for (int i = -60; i <= 60; ++i)
    for (int j = -40; j <= 40; ++j)
    {
      km::PointNormal p;
      p.getVector3fMap() = Eigen::Vector3f(0.01f * i, 0.01f * j, 1.5f);
      p.getNormalVector3fMap() = Eigen::Vector3f(0.0f, 0.0f, -1.0f);
      wall.push_back(p);
    }
  const km::FeatureSet features = km::computeFeatures(wall, km::FeatureSettings());
  ASSERT_FALSE(features.empty());
  const auto result = km::alignFeatures(features, features, km::FbrSettings());
  expectFailure(result);
  EXPECT_NE(result.reason.find("rejected"), std::string::npos) << result.reason;
}

TEST(FbrBadInput, NonFiniteDescriptorsAreIgnored)
{
  km::FeatureSet a = syntheticFeatures(100, 33, 8);
  a.descriptors.row(3).setConstant(std::numeric_limits<float>::quiet_NaN());
  a.keypoints[5].x() = std::numeric_limits<float>::infinity();
  const auto result = km::alignFeatures(a, a, km::FbrSettings());
  // The same features on both sides: the identity, from the 98 finite ones.
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_EQ(result.inliers, 98);
  EXPECT_LT(result.T_target_source.translation().norm(), 1e-5);
  EXPECT_LT(rotationErrorDeg(result.T_target_source, Eigen::Isometry3d::Identity()), 1e-3);
}

TEST(Fbr, KnownSyntheticMotionIsRecoveredAndDeterministic)
{
  const km::FeatureSet target = syntheticFeatures(300, 33, 9);
  km::FeatureSet source = target;
  const Eigen::Isometry3d motion = km::test::motion(10, -20, 5, 0.1, 0.05, -0.2);
  for (auto& p : source.keypoints) p = (motion.cast<float>() * p).eval();
  // A third of the source descriptors scrambled: outliers RANSAC must reject.
  for (int i = 0; i < 100; ++i) source.descriptors.row(3 * i) = km::FeatureSet::Descriptors::Random(1, 33).cwiseAbs();
  km::FbrSettings settings;
  const auto a = km::alignFeatures(target, source, settings);
  settings.num_threads = 1;
  const auto b = km::alignFeatures(target, source, settings);
  ASSERT_TRUE(a.converged) << a.reason;
  EXPECT_LT(rotationErrorDeg(a.T_target_source, motion.inverse()), 1e-3);
  EXPECT_LT(translationError(a.T_target_source, motion.inverse()), 1e-4);
  EXPECT_GE(a.inliers, 190);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_TRUE(a.T_target_source.matrix().isApprox(b.T_target_source.matrix()));
}

namespace
{
namespace dm = km::descriptor_matching;

/// Squared distance of two rows in double, the reference both float paths approximate.
double exactSq(const km::FeatureSet::Descriptors& a, Eigen::Index i, const km::FeatureSet::Descriptors& b, Eigen::Index j)
{
  return (a.row(i).cast<double>() - b.row(j).cast<double>()).squaredNorm();
}

/// Equal up to `tolerance`; an infinity (no second neighbour) only equals itself.
void expectClose(float a, float b, double tolerance, const std::string& what)
{
  if (std::isinf(a) || std::isinf(b))
    EXPECT_EQ(a, b) << what;
  else
    EXPECT_NEAR(a, b, tolerance) << what;
}

/// How often the two paths picked different neighbours: `exact_ties` where the two candidates are
/// exactly as near (identical rows), which each path breaks by its own rounding; `near_ties` where
/// they are as near up to rounding. PFH's histograms are multiples of one float increment, so their
/// distances coincide (but for that increment's rounding) hundreds of times in a frame.
struct Differences
{
  int exact_ties = 0;
  int near_ties = 0;
};

/// The portable and AVX2 searches of `queries` against `refs` agree. The two round differently (FMA,
/// another summation order), so a nearest neighbour may differ only where the two candidates are
/// equally near up to float rounding: within 1e-5 of |q|^2 + max |r|^2, the scale of the error of the
/// |q|^2 + |r|^2 - 2 q.r expansion both use (float epsilon is 1.2e-7).
Differences expectSameMatches(const km::FeatureSet::Descriptors& queries, const km::FeatureSet::Descriptors& refs,
                              int threads)
{
  dm::NearestNeighbours portable, avx2;
  std::vector<int> portable_ref, avx2_ref;
  dm::portableNearest(queries, refs, threads, &portable, &portable_ref);
  dm::avx2Nearest(queries, refs, threads, &avx2, &avx2_ref);
  const Eigen::VectorXd query_sq = queries.cast<double>().rowwise().squaredNorm();
  const Eigen::VectorXd ref_sq = refs.cast<double>().rowwise().squaredNorm();
  const double max_ref_sq = ref_sq.size() > 0 ? ref_sq.maxCoeff() : 0.0;
  const double max_query_sq = query_sq.size() > 0 ? query_sq.maxCoeff() : 0.0;
  Differences differences;
  EXPECT_EQ(portable.best.size(), static_cast<size_t>(queries.rows()));
  EXPECT_EQ(avx2.best.size(), portable.best.size());
  EXPECT_EQ(avx2_ref.size(), portable_ref.size());
  if (avx2.best.size() != portable.best.size() || avx2_ref.size() != portable_ref.size()) return differences;
  for (Eigen::Index q = 0; q < static_cast<Eigen::Index>(portable.best.size()); ++q)
  {
    const double tolerance = 1e-5 * (query_sq[q] + max_ref_sq);
    const std::string what = "query " + std::to_string(q);
    expectClose(portable.best_sq[q], avx2.best_sq[q], tolerance, what);
    expectClose(portable.second_sq[q], avx2.second_sq[q], tolerance, what);
    const int a = portable.best[q], b = avx2.best[q];
    if (a == b) continue;
    if (a < 0 || b < 0)
    {
      ADD_FAILURE() << what << " has a nearest reference in one path only: " << a << ", " << b;
      continue;
    }
    const double da = exactSq(queries, q, refs, a), db = exactSq(queries, q, refs, b);
    ++(da == db ? differences.exact_ties : differences.near_ties);
    EXPECT_NEAR(da, db, tolerance)
        << what << ": portable nearest " << a << ", AVX2 nearest " << b;
  }
  for (Eigen::Index r = 0; r < static_cast<Eigen::Index>(portable_ref.size()); ++r)
  {
    const int a = portable_ref[r], b = avx2_ref[r];
    if (a == b) continue;
    if (a < 0 || b < 0)
    {
      ADD_FAILURE() << "reference " << r << " has a nearest query in one path only: " << a << ", " << b;
      continue;
    }
    const double da = exactSq(queries, a, refs, r), db = exactSq(queries, b, refs, r);
    ++(da == db ? differences.exact_ties : differences.near_ties);
    EXPECT_NEAR(da, db, 1e-5 * (ref_sq[r] + max_query_sq))
        << "reference " << r << ": portable nearest query " << a << ", AVX2 " << b;
  }
  return differences;
}
}  // namespace

TEST(FbrMatching, Avx2AndPortableSearchesFindTheSameNeighbours)
{
  if (!dm::avx2Available()) GTEST_SKIP() << "the CPU lacks AVX2/FMA (or this build has no AVX2 path)";
  // Real FPFH and PFH histograms of the carton and its scene, the sets alignFeatures matches.
  const MilkFixture& f = milk();
  ASSERT_TRUE(f.scene && f.model);
  for (auto descriptor : {km::DescriptorType::Fpfh, km::DescriptorType::Pfh})
  {
    const km::FeatureSettings settings = objectSettings(km::KeypointType::Uniform, descriptor);
    const km::FeatureSet scene = km::computeFeatures(*f.scene, settings);
    const km::FeatureSet model = km::computeFeatures(*f.model, settings);
    ASSERT_GT(scene.descriptors.rows(), 1000);
    ASSERT_GT(model.descriptors.rows(), 100);
    for (int threads : {1, 2})
    {
      const Differences d = expectSameMatches(model.descriptors, scene.descriptors, threads);
      std::printf("[%s, %d threads] %ld x %ld descriptors: picked differently at exact ties %d, near-ties %d\n",
                  km::toString(descriptor).c_str(), threads, static_cast<long>(model.descriptors.rows()),
                  static_cast<long>(scene.descriptors.rows()), d.exact_ties, d.near_ties);
    }
  }
  // Counts that are no multiple of the AVX2 tiles (4 queries x 16 references), and duplicated rows:
  // exact ties, which the paths may break differently (Eigen's product rounds rows at the end of a
  // block differently from the others), but within the rounding tolerance.
  for (int nq : {1, 3, 5, 37})
    for (int nr : {1, 2, 15, 17, 50})
    {
      km::FeatureSet::Descriptors queries = km::FeatureSet::Descriptors::Random(nq, 33).cwiseAbs() * 100.0f;
      km::FeatureSet::Descriptors refs = km::FeatureSet::Descriptors::Random(nr, 33).cwiseAbs() * 100.0f;
      if (nr > 2) refs.row(nr - 1) = refs.row(1);
      if (nq > 2) queries.row(nq - 1) = queries.row(0);
      SCOPED_TRACE(testing::Message() << nq << " queries, " << nr << " references");
      const Differences d = expectSameMatches(queries, refs, 2);
      EXPECT_EQ(d.near_ties, 0);
    }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
