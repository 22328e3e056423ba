// Verified registration: "converged" only for an answer the two clouds bear out, on pairs whose
// truth is known: unrelated scenes, a repeated and a symmetric scene, a wide baseline, real frames.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/common/transforms.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/verified_registration.h>

#include "simulated_keyframe.h"
#include "test_data.h"

using namespace kinect_mapping;
using kinect_mapping::test::dataPath;
using kinect_mapping::test::rotationErrorDeg;
using kinect_mapping::test::translationError;

namespace
{
constexpr double kVoxel = 0.01;

struct View
{
  CloudNormal::Ptr cloud;
  std::shared_ptr<const FeatureSet> features;
};

View withFeatures(const CloudNormal::Ptr& cloud, const FeatureSettings& settings = FeatureSettings())
{
  return {cloud, std::make_shared<FeatureSet>(computeFeatures(*cloud, settings))};
}

Cloud::Ptr loadPcd(const std::string& relative)
{
  auto cloud = std::make_shared<Cloud>();
  if (pcl::io::loadPCDFile(dataPath(relative), *cloud) != 0) return nullptr;
  return cloud;
}

/// A real Kinect frame as the chain prepares it: image-grid normals and a 1 cm voxel grid.
View realFrame(const std::string& relative)
{
  const Cloud::Ptr organized = loadPcd(relative);
  if (!organized) return {};
  DownsampleSettings down;
  down.voxel_size = kVoxel;
  return withFeatures(downsampleWithNormals(*organized, OrganizedNormalSettings(), down));
}

struct Outcome
{
  RegistrationResult result;
  double rotation_deg = 0.0;
  double translation = 0.0;

  bool right(double max_deg, double max_m) const { return rotation_deg < max_deg && translation < max_m; }
};

/// registerVerified from the identity with the chain's default settings; the errors are against
/// `truth` when there is one.
Outcome registerPair(const char* label, const View& target, const View& source, RegistrationMethod method,
                     const Isometry* truth = nullptr)
{
  const IcpSettings icp;
  FbrSettings fbr;
  fbr.voxel_size = kVoxel;
  const VerificationSettings verification;
  const RegistrationTarget prepared(target.cloud, target.features, icp, verification);
  Outcome out;
  const Isometry identity = Isometry::Identity();
  out.result = registerVerified(prepared, *source.cloud, source.features.get(), &identity, method, icp,
                                fbr, verification);
  char error[64] = "";
  if (truth)
  {
    out.rotation_deg = rotationErrorDeg(out.result.T_target_source, *truth);
    out.translation = translationError(out.result.T_target_source, *truth);
    std::snprintf(error, sizeof(error), ", off by %.2f deg %.3f m", out.rotation_deg, out.translation);
  }
  const Verification& v = out.result.verification;
  std::printf("[%s, %s] converged %d%s; overlap %.3f free space %.3f visible %d hypotheses %d runner-up %.3f; "
              "reason '%s'\n",
              label, toString(method).c_str(), out.result.converged, error, v.overlap, v.free_space,
              v.visible_points, v.hypotheses, v.runner_up_score, out.result.reason.c_str());
  return out;
}

/// Not converged, with a reason; whatever pose the check saw, it turned down.
void expectFailure(const Outcome& out)
{
  EXPECT_FALSE(out.result.converged);
  EXPECT_FALSE(out.result.reason.empty());
  EXPECT_TRUE(!out.result.verification.checked || !out.result.verification.verified) << out.result.reason;
}

/// Camera-to-world pose at `position` looking along `forward` (not vertical), image rows level.
Isometry lookingAlong(const Eigen::Vector3d& position, const Eigen::Vector3d& forward)
{
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Isometry pose = Isometry::Identity();
  pose.linear() << x, z.cross(x), z;
  pose.translation() = position;
  return pose;
}

Isometry yawed(double degrees)
{
  return Isometry(Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
}

SceneBox plainBox(const Eigen::Vector3d& center, const Eigen::Vector3d& half_extents, double yaw_deg = 0.0)
{
  SceneBox box;
  box.center = center;
  box.half_extents = half_extents;
  box.rotation = yawed(yaw_deg).linear();
  box.look.pattern = SurfacePattern::kPlain;
  return box;
}

/// A floor far wider than any view, so that no edge of it tells one place from another.
SimulatedScene floorScene()
{
  SimulatedScene scene;
  scene.boxes.push_back(plainBox({0.0, 0.0, -0.05}, {10.0, 10.0, 0.05}));
  return scene;
}

View simulatedView(const SimulatedScene& scene, const Isometry& T_world_camera, unsigned seed)
{
  return withFeatures(test::simulatedKeyframeCloud(scene, T_world_camera, seed));
}

constexpr double kRowSpacing = 0.4;

/// Boxes 20 cm square every kRowSpacing along x, far longer than a view's window: no camera below
/// sees an end of the row. All 30 cm tall, or of 12 to 48 cm in a pattern that repeats every 7.
SimulatedScene rowOfBoxes(bool varied_heights)
{
  SimulatedScene scene = floorScene();
  for (int i = -8; i <= 8; ++i)
  {
    const double half_height = varied_heights ? 0.06 + 0.03 * ((i + 8) * 3 % 7) : 0.15;
    scene.boxes.push_back(plainBox({i * kRowSpacing, 0.0, half_height}, {0.1, 0.1, half_height}));
  }
  return scene;
}

/// 1.5 m in front of the row and 1.2 m up, looking down at it, `shift` spacings along it.
Isometry rowCamera(int shift)
{
  return lookingAlong({shift * kRowSpacing, -1.5, 1.2}, Eigen::Vector3d(0.0, 1.0, -0.8));
}

/// Boxes around the origin with a 180 deg symmetry about the vertical through it (each box of a pair
/// is the other turned by 180 deg), all yawed by `yaw_deg`; without `symmetric` the first two pairs
/// lose a box each.
SimulatedScene symmetricLayout(bool symmetric, double yaw_deg)
{
  SimulatedScene scene = floorScene();
  scene.boxes.push_back(plainBox({0.0, 0.0, 0.1}, {0.2, 0.08, 0.1}, yaw_deg));
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs = {{{0.35, 0.2, 0.2}, {0.08, 0.08, 0.2}},
                                                                          {{-0.3, 0.3, 0.12}, {0.06, 0.12, 0.12}},
                                                                          {{0.15, 0.35, 0.25}, {0.05, 0.05, 0.25}},
                                                                          {{0.5, -0.1, 0.1}, {0.1, 0.05, 0.1}}};
  for (size_t k = 0; k < pairs.size(); ++k)
  {
    const Eigen::Vector3d& c = pairs[k].first;
    scene.boxes.push_back(plainBox(c, pairs[k].second, yaw_deg));
    if (symmetric || k > 1) scene.boxes.push_back(plainBox({-c.x(), -c.y(), c.z()}, pairs[k].second, yaw_deg));
  }
  return scene;
}

/// `height` above the origin, looking straight down.
Isometry lookingDown(double height)
{
  Isometry pose = Isometry::Identity();
  pose.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  pose.translation() = Eigen::Vector3d(0.0, 0.0, height);
  return pose;
}
}  // namespace

// Two rooms that share nothing: whatever ICP or RANSAC settles on, it must not come out converged.
TEST(Verification, UnrelatedScenesAreNotVerified)
{
  const View room = realFrame("pcl/pairwise/capture0001.pcd");
  const View office = realFrame("pcl/objects/office1.pcd");
  ASSERT_TRUE(room.cloud && office.cloud) << "missing " << dataPath("pcl");
  for (auto method : {RegistrationMethod::Icp, RegistrationMethod::Fbr, RegistrationMethod::FbrIcp})
  {
    SCOPED_TRACE(toString(method));
    expectFailure(registerPair("office onto room", room, office, method));
    expectFailure(registerPair("room onto office", office, room, method));
  }
}

// Identical boxes every 40 cm on a plain floor, seen by two cameras one spacing apart: every window
// of the row looks the same, so shifts of 0 and +-1 spacing explain the views alike and no verdict
// can know the true one.
TEST(Verification, ARowOfIdenticalBoxesIsAmbiguous)
{
  const SimulatedScene scene = rowOfBoxes(false);
  const Isometry truth = rowCamera(0).inverse() * rowCamera(1);
  const View target = simulatedView(scene, rowCamera(0), 1);
  const View source = simulatedView(scene, rowCamera(1), 2);
  for (auto method : {RegistrationMethod::Fbr, RegistrationMethod::FbrIcp})
  {
    SCOPED_TRACE(toString(method));
    const Outcome out = registerPair("row", target, source, method, &truth);
    EXPECT_TRUE(!out.result.converged || out.right(5.0, 0.10));
    EXPECT_FALSE(out.result.converged);
    EXPECT_EQ(out.result.reason.rfind("ambiguous", 0), 0u) << out.result.reason;
    EXPECT_GE(out.result.verification.runner_up_score, VerificationSettings().ambiguity_ratio);
  }
}

// The symmetric layout seen from straight above its centre: a camera turned about that vertical by
// 30 or 90 deg sees what it would see turned by another 180 deg, so the true turn and the symmetric
// one fit the views equally. With two boxes taken away the turn is unique and must be found.
TEST(Verification, ASymmetricSceneIsAmbiguous)
{
  const Isometry T_world_target = lookingDown(1.0);
  for (bool symmetric : {true, false})
  {
    const SimulatedScene scene = symmetricLayout(symmetric, 30.0);
    const View target = simulatedView(scene, T_world_target, 1);
    for (double turn : {30.0, 90.0})
    {
      const Isometry T_world_source = yawed(turn) * T_world_target;
      const Isometry truth = T_world_target.inverse() * T_world_source;
      const View source = simulatedView(scene, T_world_source, 2);
      SCOPED_TRACE(testing::Message() << (symmetric ? "symmetric" : "two boxes missing") << ", turned " << turn);
      const Outcome out = registerPair(symmetric ? "symmetric" : "asymmetric", target, source,
                                       RegistrationMethod::FbrIcp, &truth);
      EXPECT_TRUE(!out.result.converged || out.right(5.0, 0.10));
      if (symmetric)
      {
        EXPECT_FALSE(out.result.converged);
        EXPECT_EQ(out.result.reason.rfind("ambiguous", 0), 0u) << out.result.reason;
      }
      else
      {
        EXPECT_TRUE(out.result.converged) << out.result.reason;
        EXPECT_TRUE(out.right(5.0, 0.10));
      }
    }
  }
}

// Where a plain floor fills most of the view, a pose that sets every box on one of another height
// keeps nearly all points on the target's surface (measured: overlap 0.970, free space 0.030) and
// sees more of the target than the truth does (overlap 0.997, free space 0.000, a sixth fewer points
// in view). Its few contradictions must outweigh its extra points, or fbr_icp would prefer it.
TEST(Verification, TheTruthOutscoresAPoseThatMisplacesEveryBox)
{
  const SimulatedScene row = rowOfBoxes(true);
  const View target = simulatedView(row, rowCamera(0), 1), source = simulatedView(row, rowCamera(1), 2);
  const VerificationSettings settings;
  const VerificationTarget checked_target(target.cloud, settings);
  const VerificationSource checked_source(*source.cloud, settings);
  const Verification wrong = verifyRegistration(checked_target, checked_source, Isometry::Identity(), settings);
  const Verification right =
      verifyRegistration(checked_target, checked_source, rowCamera(0).inverse() * rowCamera(1), settings);
  EXPECT_TRUE(right.verified) << right.reason;
  EXPECT_GT(wrong.free_space, 0.0);
  EXPECT_LT(verificationScore(wrong), verificationScore(right))
      << "wrong: overlap " << wrong.overlap << ", free space " << wrong.free_space << "; right: overlap "
      << right.overlap << ", free space " << right.free_space;
}

// The carton cropped from its scene, moved by 40 deg and 30 cm: far outside ICP's basin, so the
// answer must come from FBR's hypotheses, and the check must accept the right one.
TEST(Verification, WideBaselineMilkIsVerified)
{
  const Cloud::Ptr scene = loadPcd("pcl/objects/milk_cartoon_all_small_clorox.pcd");
  const Cloud::Ptr model = loadPcd("pcl/objects/milk.pcd");
  ASSERT_TRUE(scene && model) << "missing " << dataPath("pcl/objects");
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : *model) c += p.getVector3fMap().cast<double>();
  c /= static_cast<double>(model->size());
  Isometry motion = Isometry::Identity();
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();
  motion.linear() = Eigen::AngleAxisd(40.0 * M_PI / 180.0, axis).toRotationMatrix();
  motion.translation() = c + Eigen::Vector3d(0.12, -0.08, 0.14).normalized() * 0.30 - motion.linear() * c;
  auto moved = std::make_shared<Cloud>();
  pcl::transformPointCloud(*model, *moved, motion.matrix().cast<float>());

  // As test_fbr prepares the unorganized clouds, with its radii for an object a few cm across.
  FeatureSettings features;
  features.voxel_size = kVoxel;
  features.keypoint_radius = kVoxel;
  features.max_keypoints = 1 << 20;
  features.descriptor_spacing = kVoxel;
  features.descriptor_radius = 5.0 * kVoxel;
  features.normal_radius = 2.0 * kVoxel;
  const auto prepare = [&](const Cloud::ConstPtr& cloud) {
    pcl::VoxelGrid<Point> grid;
    grid.setInputCloud(cloud);
    grid.setLeafSize(kVoxel, kVoxel, kVoxel);
    Cloud voxels;
    grid.filter(voxels);
    return withFeatures(computeNormals(voxels, NormalSettings(), Eigen::Vector3f::Zero()), features);
  };
  const Isometry truth = motion.inverse();
  const Outcome out = registerPair("milk 40 deg 30 cm", prepare(scene), prepare(moved), RegistrationMethod::FbrIcp,
                                   &truth);
  EXPECT_TRUE(out.result.converged) << out.result.reason;
  EXPECT_TRUE(out.result.verification.verified) << out.result.verification.reason;
  EXPECT_LT(out.rotation_deg, 2.0);
  EXPECT_LT(out.translation, 0.02);
}

// Consecutive real frames: the right answer passes the check with nearly all of the view on the
// other frame's surface. Two frames further apart, ICP from the identity settles in a wrong
// minimum, and the check turns it down.
TEST(Verification, RealFramesRightIsVerifiedWrongIsNot)
{
  const View first = realFrame("pcl/pairwise/capture0001.pcd");
  const View second = realFrame("pcl/pairwise/capture0002.pcd");
  const View fourth = realFrame("pcl/pairwise/capture0004.pcd");
  ASSERT_TRUE(first.cloud && second.cloud && fourth.cloud) << "missing " << dataPath("pcl/pairwise");

  const Outcome right = registerPair("capture 1 <- 2", first, second, RegistrationMethod::FbrIcp);
  EXPECT_TRUE(right.result.converged) << right.result.reason;
  EXPECT_GT(right.result.verification.overlap, 0.8);
  EXPECT_GE(right.result.verification.free_space, 0.0);
  EXPECT_LT(right.result.verification.free_space, 0.1);

  const Outcome wrong = registerPair("capture 2 <- 4", second, fourth, RegistrationMethod::Icp);
  EXPECT_FALSE(wrong.result.converged);
  EXPECT_TRUE(wrong.result.verification.checked);
  EXPECT_FALSE(wrong.result.verification.reason.empty());
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
