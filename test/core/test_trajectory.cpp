#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>

#include <kinect_mapping/trajectory.h>

#include "test_data.h"

using namespace kinect_mapping;

namespace
{
std::string tempPath(const std::string& name)
{
  return "/tmp/kinect_mapping_test_trajectory_" + std::to_string(::getpid()) + "_" + name;
}

void writeText(const std::string& path, const std::string& text)
{
  std::ofstream out(path);
  out << text;
}

template <typename Action>
std::string errorOf(Action action)
{
  try
  {
    action();
  }
  catch (const std::runtime_error& error)
  {
    return error.what();
  }
  ADD_FAILURE() << "expected std::runtime_error";
  return "";
}

// A smooth 20 s hand-held-like trajectory sampled at `rate` Hz.
Trajectory makeTrajectory(double rate = 30.0, double duration = 20.0, double start = 1305031102.0)
{
  Trajectory trajectory;
  const int count = static_cast<int>(duration * rate);
  for (int k = 0; k < count; ++k)
  {
    const double t = k / rate;
    StampedPose pose;
    pose.timestamp = start + t;
    pose.pose = test::motion(10.0 * std::sin(0.3 * t), 20.0 * std::sin(0.2 * t), 18.0 * t, 1.5 * std::cos(0.3 * t),
                             std::sin(0.4 * t), 1.3 + 0.1 * std::sin(t));
    trajectory.push_back(pose);
  }
  return trajectory;
}

Trajectory transformed(const Trajectory& trajectory, const Isometry& T_new_old)
{
  Trajectory result = trajectory;
  for (StampedPose& pose : result)
    pose.pose = T_new_old * pose.pose;
  return result;
}
}  // namespace

TEST(Trajectory, TumFileRoundTrip)
{
  const Trajectory original = makeTrajectory(10.0, 3.0);
  const std::string path = tempPath("roundtrip.txt");
  writeTumTrajectory(path, original);
  const Trajectory loaded = readTumTrajectory(path);
  ASSERT_EQ(loaded.size(), original.size());
  for (size_t k = 0; k < original.size(); ++k)
  {
    EXPECT_NEAR(loaded[k].timestamp, original[k].timestamp, 1e-6);
    EXPECT_LT(test::translationError(loaded[k].pose, original[k].pose), 1e-8);
    EXPECT_LT(test::rotationErrorDeg(loaded[k].pose, original[k].pose), 1e-6);
  }
  std::remove(path.c_str());
}

TEST(Trajectory, ReadsCommentsAndNormalizesQuaternions)
{
  const std::string path = tempPath("comments.txt");
  writeText(path,
            "# ground truth trajectory\n"
            "# timestamp tx ty tz qx qy qz qw\n"
            "\n"
            "1.0 1 2 3 0 0 0 2   # unnormalized identity\n"
            "2.0,4,5,6,0,0,0.7071068,0.7071068\n");
  const Trajectory loaded = readTumTrajectory(path);
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_TRUE(loaded[0].pose.linear().isIdentity(1e-12));
  EXPECT_TRUE(loaded[0].pose.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_NEAR(rotationAngle(loaded[1].pose), M_PI / 2, 1e-6);
  std::remove(path.c_str());
}

TEST(Trajectory, ErrorsNameFileAndLine)
{
  const std::string path = tempPath("bad.txt");
  writeText(path, "# header\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf([&] { readTumTrajectory(path); }).find(path + ":3: expected 8 values"), std::string::npos);
  writeText(path, "1.0 0 0 0 0 0 0 1\n2.0 0 0 zero 0 0 0 1\n");
  EXPECT_NE(errorOf([&] { readTumTrajectory(path); }).find(path + ":2: not a number"), std::string::npos);
  writeText(path, "1.0 0 0 0 0 0 0 0\n");
  EXPECT_NE(errorOf([&] { readTumTrajectory(path); }).find(path + ":1: quaternion"), std::string::npos);
  writeText(path, "1.0 nan 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf([&] { readTumTrajectory(path); }).find(path + ":1:"), std::string::npos);
  std::remove(path.c_str());
  EXPECT_NE(errorOf([&] { readTumTrajectory(path); }).find(path + ": cannot open"), std::string::npos);
}

TEST(Trajectory, AssociationIsGreedyAndUnique)
{
  const std::vector<double> first = {1.00, 1.10, 1.20, 1.30};
  const std::vector<double> second = {1.205, 1.011, 1.019, 1.50, 1.095};
  const std::vector<Match> matches = associateTimestamps(first, second, 0.02);
  // 1.00 pairs with 1.011 (closer than 1.019); 1.019 stays unmatched; 1.30 has no partner.
  ASSERT_EQ(matches.size(), 3u);
  EXPECT_EQ(matches[0], Match(0, 1));
  EXPECT_EQ(matches[1], Match(1, 4));
  EXPECT_EQ(matches[2], Match(2, 0));
  // An offset shifts the second list before matching.
  EXPECT_EQ(associateTimestamps({2.0}, {1.0}, 0.02, 1.0).size(), 1u);
}

TEST(Trajectory, AteOfIdenticalAndRigidlyMovedCopyIsZero)
{
  const Trajectory gt = makeTrajectory();
  const AteResult self = computeAte(gt, gt);
  EXPECT_EQ(self.matches.size(), gt.size());
  EXPECT_LT(self.rmse, 1e-9);
  EXPECT_LT(self.max, 1e-9);

  const Isometry moved = test::motion(30, -50, 120, 2.0, -3.0, 0.5);
  const AteResult rigid = computeAte(gt, transformed(gt, moved));
  EXPECT_LT(rigid.rmse, 1e-9);
  EXPECT_LT(test::translationError(rigid.T_gt_est, moved.inverse()), 1e-9);
  EXPECT_LT(test::rotationErrorDeg(rigid.T_gt_est, moved.inverse()), 1e-6);

  const RpeResult rpe = computeRpe(gt, transformed(gt, moved));
  EXPECT_LT(rpe.translation_rmse, 1e-9);
  EXPECT_LT(rpe.rotation_rmse_deg, 1e-6);
}

TEST(Trajectory, AteOfGaussianPositionNoiseIsSigmaSqrt3)
{
  const Trajectory gt = makeTrajectory(30.0, 60.0);
  const double sigma = 0.01;
  std::mt19937 generator(42);
  std::normal_distribution<double> noise(0.0, sigma);
  Trajectory estimate = transformed(gt, test::motion(5, 10, 90, 1, 2, 3));
  for (StampedPose& pose : estimate)
  {
    pose.pose.translation() += Eigen::Vector3d(noise(generator), noise(generator), noise(generator));
    pose.timestamp += 0.004;  // still associates within 0.02 s
  }
  const AteResult ate = computeAte(gt, estimate);
  EXPECT_EQ(ate.matches.size(), gt.size());
  // 1800 samples: the RMSE of a 3D Gaussian is sigma * sqrt(3) within a few percent; alignment
  // absorbs 6 of 5400 degrees of freedom.
  EXPECT_NEAR(ate.rmse, sigma * std::sqrt(3.0), 0.05 * sigma * std::sqrt(3.0));
  // Mean of a chi distribution with 3 dof: sigma * 2 * sqrt(2 / pi).
  EXPECT_NEAR(ate.mean, sigma * 2.0 * std::sqrt(2.0 / M_PI), 0.05 * sigma * 1.6);
  EXPECT_GE(ate.max, ate.median);
  EXPECT_GE(ate.median, ate.min);
}

TEST(Trajectory, RpeMatchesHandComputedExample)
{
  // Ground truth moves 1 m along x per second without turning. The estimate, at the same stamps,
  // moves 1 m along x and turns 10 degrees about z in the first second, then repeats that
  // relative motion exactly.
  const double yaw = 10.0 * M_PI / 180.0;
  Trajectory gt, est;
  Isometry est_pose = Isometry::Identity();
  Isometry step = Isometry::Identity();
  step.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  step.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  for (int k = 0; k < 4; ++k)
  {
    StampedPose g, e;
    g.timestamp = e.timestamp = 100.0 + k;
    g.pose.translation() = Eigen::Vector3d(k, 0.0, 0.0);
    e.pose = est_pose;
    gt.push_back(g);
    est.push_back(e);
    est_pose = est_pose * step;
  }
  // Pairs (0,1) and (1,2); (2,3) ends on the last pose and is skipped as evaluate_rpe.py does.
  // Each pair: gt motion = translate (1,0,0); est motion = step. E = gt^-1 * step has translation
  // (1,0,0) - (1,0,0) = 0 and rotation 10 degrees.
  const RpeResult rpe = computeRpe(gt, est);
  ASSERT_EQ(rpe.pairs.size(), 2u);
  EXPECT_EQ(rpe.pairs[0], Match(0, 1));
  EXPECT_EQ(rpe.pairs[1], Match(1, 2));
  EXPECT_NEAR(rpe.translation_rmse, 0.0, 1e-12);
  EXPECT_NEAR(rpe.rotation_rmse_deg, 10.0, 1e-9);
  EXPECT_NEAR(rpe.rotation_mean_deg, 10.0, 1e-9);

  // Now the estimate translates 1.2 m along y instead of x each second (no rotation):
  // E = (gt motion)^-1 * est motion = translate (-1, 1.2, 0): 1.562 m.
  for (int k = 0; k < 4; ++k)
  {
    est[k].pose = Isometry::Identity();
    est[k].pose.translation() = Eigen::Vector3d(0.0, 1.2 * k, 0.0);
  }
  const RpeResult shifted = computeRpe(gt, est);
  EXPECT_NEAR(shifted.translation_rmse, std::sqrt(1.0 + 1.44), 1e-12);
  EXPECT_NEAR(shifted.translation_mean, std::sqrt(1.0 + 1.44), 1e-12);
  EXPECT_NEAR(shifted.rotation_rmse_deg, 0.0, 1e-9);
}

TEST(Trajectory, RpeOfConstantYawDrift)
{
  // Ground truth walks 0.5 m/s along x; the estimate drifts 1 degree per second in yaw about
  // its own start. Over 1 s pairs the relative rotation error is 1 degree.
  Trajectory gt, est;
  for (int k = 0; k < 300; ++k)
  {
    const double t = k / 30.0;
    StampedPose g;
    g.timestamp = 50.0 + t;
    g.pose.translation() = Eigen::Vector3d(0.5 * t, 0.0, 0.0);
    StampedPose e = g;
    e.pose.linear() = Eigen::AngleAxisd(t * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    gt.push_back(g);
    est.push_back(e);
  }
  const RpeResult rpe = computeRpe(gt, est);
  EXPECT_GT(rpe.pairs.size(), 200u);
  EXPECT_NEAR(rpe.rotation_rmse_deg, 1.0, 1e-6);
  EXPECT_NEAR(rpe.rotation_max_deg, 1.0, 1e-6);
}

TEST(Trajectory, TooLittleOverlapIsAnError)
{
  const Trajectory gt = makeTrajectory(30.0, 2.0, 100.0);
  const Trajectory later = makeTrajectory(30.0, 2.0, 200.0);
  EXPECT_THROW(computeAte(gt, later), std::runtime_error);
  EXPECT_THROW(computeRpe(gt, later), std::runtime_error);
  EXPECT_THROW(computeAte(gt, Trajectory()), std::runtime_error);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
