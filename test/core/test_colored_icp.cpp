// The photometric term of ICP (icp/photometric_weight, colored ICP after Park, Zhou and Koltun 2017):
// the tangent-plane intensity gradients it fits; a textured wall moved along itself, which geometry
// cannot register and color can; no change where the color is constant or missing; and the real
// grabber frames, whose color is registered to their depth, chained and registered both ways.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/icp.h>

#include "../../src/core/photometric_term.h"
#include "test_data.h"

using namespace kinect_mapping;
using kinect_mapping::test::dataPath;
using kinect_mapping::test::motion;
using kinect_mapping::test::rotationErrorDeg;
using kinect_mapping::test::translationError;

namespace
{
// Park et al.'s balance (sigma = 0.968) in the units of icp/photometric_weight.
constexpr double kWeight = 0.033;
constexpr IcpVariant kVariants[] = {IcpVariant::Generalized, IcpVariant::PointToPlane};

// A smooth texture of the wall's plane coordinates (m): blobs about 10 cm across, intensity in
// [0.15, 0.85], no direction in which it is constant.
float texture(float x, float y)
{
  const float k = static_cast<float>(2.0 * M_PI / 0.13);
  return 0.5f + 0.2f * std::sin(k * x + 0.7f * std::sin(0.6f * k * y)) * std::cos(0.8f * k * y) +
         0.15f * std::sin(0.45f * k * (x + y));
}

PointNormal gray(const Eigen::Vector3f& position, const Eigen::Vector3f& normal, float intensity)
{
  PointNormal p;
  p.getVector3fMap() = position;
  p.getNormalVector3fMap() = normal;
  p.r = p.g = p.b = static_cast<uint8_t>(std::lround(255.0f * std::min(1.0f, std::max(0.0f, intensity))));
  p.a = 255;
  return p;
}

// The wall z = 1.5 m of the target's camera, 1.2 m x 0.9 m, sampled every 1 cm from `offset` (m)
// as a 1 cm voxel grid samples it, with depth noise of `sigma` (m); the points are in the frame
// of a camera at T_target_camera, so that T_target_camera registers them onto the target.
CloudNormal::Ptr texturedWall(const Isometry& T_target_camera, float offset, float sigma, unsigned seed)
{
  std::mt19937 random(seed);
  std::normal_distribution<float> noise(0.0f, sigma);
  const Eigen::Affine3f T_camera_target = T_target_camera.inverse().cast<float>();
  const Eigen::Vector3f normal = T_camera_target.linear() * Eigen::Vector3f(0.0f, 0.0f, -1.0f);
  auto cloud = std::make_shared<CloudNormal>();
  for (float x = -0.6f + offset; x < 0.6f; x += 0.01f)
    for (float y = -0.45f + offset; y < 0.45f; y += 0.01f)
    {
      const Eigen::Vector3f on_wall(x, y, 1.5f + (sigma > 0.0f ? noise(random) : 0.0f));
      cloud->push_back(gray(T_camera_target * on_wall, normal, texture(x, y)));
    }
  return cloud;
}

IcpSettings withWeight(IcpVariant variant, double weight)
{
  IcpSettings settings;
  settings.variant = variant;
  settings.photometric_weight = weight;
  return settings;
}

// The corner of a room (floor, side wall, back wall), every direction constrained by geometry; the
// color of every point is `rgb`.
CloudNormal::Ptr corner(const Isometry& T_target_camera, uint8_t rgb, float sigma, unsigned seed)
{
  std::mt19937 random(seed);
  std::normal_distribution<float> noise(0.0f, sigma);
  const Eigen::Affine3f T = T_target_camera.inverse().cast<float>();
  auto cloud = std::make_shared<CloudNormal>();
  const auto add = [&](const Eigen::Vector3f& origin, const Eigen::Vector3f& u, const Eigen::Vector3f& v) {
    const Eigen::Vector3f n = u.cross(v).normalized();
    for (float a = 0.0f; a <= 1.0f; a += 0.01f)
      for (float b = 0.0f; b <= 1.0f; b += 0.01f)
      {
        PointNormal p = gray(T * (origin + a * u + b * v + n * noise(random)), T.linear() * n, 0.0f);
        p.r = p.g = p.b = rgb;
        cloud->push_back(p);
      }
  };
  add({-0.5f, 0.4f, 1.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 1.0f});   // floor
  add({-0.5f, -0.5f, 1.0f}, {0.0f, 0.9f, 0.0f}, {0.0f, 0.0f, 1.0f});  // side wall
  add({-0.5f, -0.5f, 2.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 0.9f, 0.0f});  // back wall
  return cloud;
}

CloudNormal::Ptr loadGrabberFrame(const std::string& stamp)
{
  pcl::PointCloud<pcl::PointXYZRGBA> raw;
  if (pcl::io::loadPCDFile(dataPath("pcl/grabber_sequences/pcd/frame_" + stamp + ".pcd"), raw) != 0) return nullptr;
  Cloud cloud;
  pcl::copyPointCloud(raw, cloud);
  return downsampleWithNormals(cloud, OrganizedNormalSettings(), DownsampleSettings());
}
}  // namespace

// A linear ramp of intensity across a tilted plane: the fitted gradient is the ramp's, in the
// plane; points without color have none and do not enter their neighbours' fits.
TEST(ColoredIcpGradients, ALinearRampOnATiltedPlaneGivesItsGradientInThePlane)
{
  const Eigen::Vector3f u = Eigen::Vector3f(1.0f, 0.0f, 0.3f).normalized();
  const Eigen::Vector3f v = Eigen::Vector3f(0.0f, 1.0f, -0.2f).normalized();
  const Eigen::Vector3f n = u.cross(v).normalized();
  const Eigen::Vector3f ramp = 2.0f * u - 1.0f * v.cross(n).cross(n);  // per metre, in the plane
  std::vector<Eigen::Vector3f> points, normals;
  std::vector<float> intensities;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
    {
      const Eigen::Vector3f p = Eigen::Vector3f(0.1f, -0.2f, 1.2f) + 0.01f * (i * u + j * v);
      points.push_back(p);
      normals.push_back(n);
      // Every seventh point has no color; the others follow the ramp.
      intensities.push_back((i * 30 + j) % 7 == 3 ? photometric::kNoIntensity
                                                  : 0.5f + 0.5f * ramp.dot(p - points.front()));
    }
  const std::vector<Eigen::Vector3f> gradients = photometric::tangentGradients(points, normals, intensities, 0.025, 2);
  ASSERT_EQ(gradients.size(), points.size());
  int fitted = 0;
  for (size_t k = 0; k < points.size(); ++k)
  {
    if (intensities[k] < 0.0f)
    {
      EXPECT_EQ(gradients[k].squaredNorm(), 0.0f) << "a point without color has no gradient";
      continue;
    }
    if (gradients[k].squaredNorm() == 0.0f) continue;  // the plane's rim: too few neighbours
    ++fitted;
    ASSERT_LT((gradients[k] - 0.5f * ramp).norm(), 1e-3f) << k;
    ASSERT_LT(std::abs(gradients[k].dot(n)), 1e-4f) << k;
  }
  EXPECT_GT(fitted, 600);
}

// The classic case geometry cannot decide: a textured wall moved 2 cm and 1.5 degrees along
// itself. Geometric ICP is flagged degenerate and stays near its start; with the photometric term
// the motion is recovered to a millimetre, in both variants.
TEST(ColoredIcpWall, ATexturedWallMovedAlongItselfIsRecoveredOnlyWithTheTerm)
{
  const Isometry truth = motion(0.0, 0.0, 1.5, 0.016, -0.012, 0.0);
  const CloudNormal::Ptr target = texturedWall(Isometry::Identity(), 0.0f, 0.0f, 1);
  const CloudNormal::Ptr source = texturedWall(truth, 0.0043f, 0.001f, 2);
  for (IcpVariant variant : kVariants)
  {
    const RegistrationResult geometric = alignIcp(target, *source, Isometry::Identity(), withWeight(variant, 0.0));
    const RegistrationResult colored = alignIcp(target, *source, Isometry::Identity(), withWeight(variant, kWeight));
    std::printf("[%s] geometric: %.1f mm %.2f deg (min eigenvalue %.2g); colored: %.2f mm %.3f deg, %d iterations\n",
                toString(variant).c_str(), 1e3 * translationError(geometric.T_target_source, truth),
                rotationErrorDeg(geometric.T_target_source, truth), geometric.min_eigenvalue,
                1e3 * translationError(colored.T_target_source, truth),
                rotationErrorDeg(colored.T_target_source, truth), colored.iterations);
    EXPECT_TRUE(geometric.degenerate) << toString(variant);
    EXPECT_GT(translationError(geometric.T_target_source, truth), 0.01) << toString(variant);
    EXPECT_TRUE(colored.converged) << toString(variant) << ": " << colored.reason;
    EXPECT_LT(translationError(colored.T_target_source, truth), 0.001) << toString(variant);
    EXPECT_LT(rotationErrorDeg(colored.T_target_source, truth), 0.1) << toString(variant);
  }
}

// With the term on, constant color (and no color at all) leaves every result as the geometric one:
// the gradients are zero and the term adds nothing to the normal equations.
TEST(ColoredIcpNoHarm, ConstantOrMissingColorGivesTheGeometricResult)
{
  const Isometry truth = motion(1.0, -0.8, 0.6, 0.02, -0.015, 0.01);
  for (uint8_t rgb : {uint8_t{180}, uint8_t{0}})
  {
    const CloudNormal::Ptr target = corner(Isometry::Identity(), rgb, 0.002f, 3);
    const CloudNormal::Ptr source = corner(truth, rgb, 0.002f, 4);
    for (IcpVariant variant : kVariants)
    {
      const RegistrationResult geometric = alignIcp(target, *source, Isometry::Identity(), withWeight(variant, 0.0));
      const RegistrationResult colored = alignIcp(target, *source, Isometry::Identity(), withWeight(variant, 0.3));
      ASSERT_TRUE(geometric.converged) << geometric.reason;
      EXPECT_LT(translationError(geometric.T_target_source, truth), 0.003);
      EXPECT_EQ(colored.iterations, geometric.iterations) << toString(variant) << ", color " << int(rgb);
      EXPECT_EQ(colored.inliers, geometric.inliers);
      EXPECT_LT(translationError(colored.T_target_source, geometric.T_target_source), 1e-12)
          << toString(variant) << ", color " << int(rgb);
      EXPECT_LT(rotationErrorDeg(colored.T_target_source, geometric.T_target_source), 1e-9);
    }
  }
}

// Three real Kinect frames with registered color, about 1 cm and 1 degree apart: with the term on,
// every registration converges, 1->2->3 chained agrees with 1->3 and each pair registered backwards
// with it forwards; the geometry here constrains every direction, so the term moves the result
// little.
TEST(ColoredIcpRealData, GrabberFramesChainAndRegisterBothWaysConsistently)
{
  const CloudNormal::Ptr frames[] = {loadGrabberFrame("20121214T142255.814212"),
                                     loadGrabberFrame("20121214T142256.068683"),
                                     loadGrabberFrame("20121214T142256.332395")};
  for (const auto& f : frames) ASSERT_TRUE(f && f->size() > 1000u);
  for (IcpVariant variant : kVariants)
  {
    const IcpSettings settings = withWeight(variant, kWeight);
    const auto align = [&](int a, int b, const IcpSettings& s) {
      const RegistrationResult r = alignIcp(frames[a], *frames[b], Isometry::Identity(), s);
      EXPECT_TRUE(r.converged) << toString(variant) << " " << a + 1 << "->" << b + 1 << ": " << r.reason;
      return r.T_target_source;
    };
    const Isometry T12 = align(0, 1, settings), T23 = align(1, 2, settings), T13 = align(0, 2, settings);
    const Isometry T21 = align(1, 0, settings), T32 = align(2, 1, settings);
    const Isometry chained = T12 * T23;
    const Isometry geometric12 = align(0, 1, withWeight(variant, 0.0));
    std::printf("[%s] chained vs direct %.2f mm %.3f deg; 1->2 vs 2->1 %.2f mm %.3f deg, 2->3 vs 3->2 %.2f mm "
                "%.3f deg; 1->2 colored vs geometric %.2f mm %.3f deg\n",
                toString(variant).c_str(), 1e3 * translationError(chained, T13), rotationErrorDeg(chained, T13),
                1e3 * translationError(T12, T21.inverse()), rotationErrorDeg(T12, T21.inverse()),
                1e3 * translationError(T23, T32.inverse()), rotationErrorDeg(T23, T32.inverse()),
                1e3 * translationError(T12, geometric12), rotationErrorDeg(T12, geometric12));
    EXPECT_LT(translationError(chained, T13), 0.003);
    EXPECT_LT(rotationErrorDeg(chained, T13), 0.15);
    EXPECT_LT(translationError(T12, T21.inverse()), 0.003);
    EXPECT_LT(rotationErrorDeg(T12, T21.inverse()), 0.15);
    EXPECT_LT(translationError(T23, T32.inverse()), 0.003);
    EXPECT_LT(rotationErrorDeg(T23, T32.inverse()), 0.15);
    EXPECT_LT(translationError(T12, geometric12), 0.01);
    EXPECT_LT(rotationErrorDeg(T12, geometric12), 0.5);
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
