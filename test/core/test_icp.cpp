#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <pcl/common/transforms.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/normals.h>

#include "test_data.h"

using namespace kinect_mapping;
using kinect_mapping::test::dataPath;
using kinect_mapping::test::motion;
using kinect_mapping::test::rotationErrorDeg;
using kinect_mapping::test::translationError;

namespace
{
CloudNormal::Ptr loadWithNormals(const std::string& file, double voxel)
{
  Cloud raw;
  if (pcl::io::loadPCDFile(dataPath(file), raw) != 0) return nullptr;
  DownsampleSettings down;
  down.voxel_size = voxel;
  down.max_range = 10.0;
  return computeNormals(*downsample(raw, down), NormalSettings());
}

CloudNormal::Ptr transformed(const CloudNormal& cloud, const Isometry& T)
{
  auto out = std::make_shared<CloudNormal>();
  pcl::transformPointCloudWithNormals(cloud, *out, T.matrix().cast<float>());
  return out;
}

// A grid of points with normals on the plane through `origin` spanned by u and v.
void addPlane(CloudNormal& cloud, const Eigen::Vector3f& origin, const Eigen::Vector3f& u,
              const Eigen::Vector3f& v, int steps)
{
  const Eigen::Vector3f n = u.cross(v).normalized();
  for (int i = 0; i < steps; ++i)
    for (int j = 0; j < steps; ++j)
    {
      PointNormal p;
      p.getVector3fMap() = origin + u * (float(i) / steps) + v * (float(j) / steps);
      p.getNormalVector3fMap() = n;
      cloud.push_back(p);
    }
}

class MilkTest : public ::testing::Test
{
protected:
  static void SetUpTestSuite()
  {
    scene_ = loadWithNormals("pcl/objects/milk_cartoon_all_small_clorox.pcd", 0.005);
    model_ = loadWithNormals("pcl/objects/milk.pcd", 0.005);
  }
  static CloudNormal::Ptr scene_, model_;
};
CloudNormal::Ptr MilkTest::scene_, MilkTest::model_;
}  // namespace

TEST_F(MilkTest, RecoversKnownMotionsOfTheModel)
{
  ASSERT_TRUE(scene_ && model_);
  ASSERT_GT(model_->size(), 500u);
  const Isometry motions[] = {motion(2, 0, 0, 0.02, 0, 0), motion(0, 5, 0, 0, 0.05, 0.02),
                              motion(2, -3, 3, -0.03, 0.02, 0.03), motion(0, 0, 5, 0.04, -0.03, 0.02)};
  for (auto variant : {IcpVariant::PointToPlane, IcpVariant::Generalized})
  {
    IcpSettings settings;
    settings.variant = variant;
    settings.max_correspondence_distance = 0.15;
    // Three voxels of this 5 mm cloud: the Kinect default (4 cm) would round off the carton.
    settings.target_plane_radius = 0.015;
    const IcpTarget target(scene_, settings);
    for (const Isometry& T_moved_model : motions)
    {
      SCOPED_TRACE(testing::Message() << toString(variant) << " motion\n" << T_moved_model.matrix());
      // The model, moved: registering it onto the scene must undo the motion.
      const auto source = transformed(*model_, T_moved_model);
      const Isometry truth = T_moved_model.inverse();
      const RegistrationResult result = alignIcp(target, *source, Isometry::Identity(), settings);
      EXPECT_TRUE(result.converged) << toString(variant) << ": " << result.reason;
      EXPECT_LT(rotationErrorDeg(result.T_target_source, truth), 0.5) << toString(variant);
      EXPECT_LT(translationError(result.T_target_source, truth), 0.01) << toString(variant);
      EXPECT_FALSE(result.degenerate) << result.min_eigenvalue;
      EXPECT_GT(result.fitness, 0.9);
    }
  }
}

TEST_F(MilkTest, StaysPutWhenSourceEqualsTarget)
{
  IcpSettings settings;
  // The solver's fixed point, without refitting the target's planes (which moves its points).
  settings.target_plane_radius = 0.0;
  const RegistrationResult result = alignIcp(scene_, *scene_, Isometry::Identity(), settings);
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_LT(rotationErrorDeg(result.T_target_source, Isometry::Identity()), 0.01);
  EXPECT_LT(translationError(result.T_target_source, Isometry::Identity()), 1e-4);
  EXPECT_NEAR(result.fitness, 1.0, 1e-6);
}

TEST(IcpDegeneracy, SinglePlaneAndCorridorAreDegenerateABoxCornerIsNot)
{
  const Eigen::Vector3f x = Eigen::Vector3f::UnitX() * 2, y = Eigen::Vector3f::UnitY() * 2,
                        z = Eigen::Vector3f::UnitZ() * 2;
  auto wall = std::make_shared<CloudNormal>();
  addPlane(*wall, Eigen::Vector3f(-1, -1, 2), x, y, 60);

  auto corridor = std::make_shared<CloudNormal>();
  addPlane(*corridor, Eigen::Vector3f(-1, 1, 0), Eigen::Vector3f::UnitZ() * 4, x, 60);     // floor
  addPlane(*corridor, Eigen::Vector3f(-1, -1, 0), y, Eigen::Vector3f::UnitZ() * 4, 60);    // left wall
  addPlane(*corridor, Eigen::Vector3f(1, -1, 0), Eigen::Vector3f::UnitZ() * 4, y, 60);     // right wall

  auto corner = std::make_shared<CloudNormal>();
  addPlane(*corner, Eigen::Vector3f(-1, -1, 3), x, y, 40);
  addPlane(*corner, Eigen::Vector3f(-1, -1, 1), y, z, 40);
  addPlane(*corner, Eigen::Vector3f(-1, 1, 1), z, x, 40);

  const Isometry nudge = motion(0.5, 0.5, 0.5, 0.01, 0.01, 0.01);
  IcpSettings settings;
  // Exact normals on a 5 cm grid: nothing to refit.
  settings.target_plane_radius = 0.0;
  const auto wall_result = alignIcp(wall, *transformed(*wall, nudge), Isometry::Identity(), settings);
  const auto corridor_result = alignIcp(corridor, *transformed(*corridor, nudge), Isometry::Identity(), settings);
  const auto corner_result = alignIcp(corner, *transformed(*corner, nudge), Isometry::Identity(), settings);
  EXPECT_TRUE(wall_result.degenerate) << wall_result.min_eigenvalue;
  EXPECT_TRUE(corridor_result.degenerate) << corridor_result.min_eigenvalue;
  EXPECT_FALSE(corner_result.degenerate) << corner_result.min_eigenvalue;
  EXPECT_TRUE(corner_result.converged) << corner_result.reason;
  EXPECT_LT(rotationErrorDeg(corner_result.T_target_source, nudge.inverse()), 0.1);
  EXPECT_LT(translationError(corner_result.T_target_source, nudge.inverse()), 0.002);
}

TEST(IcpBadInput, EmptyNanSinglePointAndCollapsedCloudsFailWithAReason)
{
  auto empty = std::make_shared<CloudNormal>();
  auto nans = std::make_shared<CloudNormal>();
  PointNormal nan_point;
  nan_point.x = nan_point.y = nan_point.z = std::numeric_limits<float>::quiet_NaN();
  nans->resize(1000, nan_point);
  auto one = std::make_shared<CloudNormal>();
  PointNormal p;
  p.x = 0.1f;
  p.y = 0.2f;
  p.z = 1.0f;
  p.normal_x = p.normal_y = 0.0f;
  p.normal_z = -1.0f;
  one->push_back(p);
  auto collapsed = std::make_shared<CloudNormal>();
  collapsed->resize(1000, p);

  const CloudNormal::Ptr inputs[] = {empty, nans, one, collapsed};
  for (const auto& target : inputs)
    for (const auto& source : inputs)
    {
      const RegistrationResult result = alignIcp(target, *source, Isometry::Identity(), IcpSettings());
      EXPECT_FALSE(result.converged && !result.degenerate);
      EXPECT_TRUE(result.T_target_source.matrix().allFinite());
      if (!result.converged) { EXPECT_FALSE(result.reason.empty()); }
    }
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
