// The checks on a stream of frames that the registration nodelet makes: stamps (frame_stamps.h)
// and the odometry's twist (twist.h); and the odometry's rejection of clouds it cannot register.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include <kinect_mapping/frame_stamps.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/twist.h>

using namespace kinect_mapping;

TEST(FrameStampMonitor, AcceptsARegularStream)
{
  FrameStampMonitor monitor;
  for (int i = 0; i < 20; ++i)
  {
    const StampCheck check = monitor.check(100.0 + i / 30.0);
    EXPECT_TRUE(check.accept) << i;
    EXPECT_EQ(check.verdict, StampVerdict::Ok) << i << " " << check.reason;
  }
  EXPECT_NEAR(monitor.typicalPeriod(), 1.0 / 30.0, 1e-9);
}

TEST(FrameStampMonitor, DropsZeroRepeatedAndLateStamps)
{
  FrameStampMonitor monitor;
  for (int i = 0; i < 5; ++i) monitor.check(10.0 + i * 0.1);
  EXPECT_EQ(monitor.check(0.0).verdict, StampVerdict::Zero);
  EXPECT_EQ(monitor.check(std::nan("")).verdict, StampVerdict::Zero);
  const StampCheck repeated = monitor.check(10.4 + 5e-7);
  EXPECT_EQ(repeated.verdict, StampVerdict::Duplicate);
  EXPECT_FALSE(repeated.accept);
  const StampCheck late = monitor.check(10.2);
  EXPECT_EQ(late.verdict, StampVerdict::OutOfOrder);
  EXPECT_FALSE(late.accept);
  // A rejected frame does not become the previous one: the stream goes on.
  EXPECT_EQ(monitor.check(10.5).verdict, StampVerdict::Ok);
}

TEST(FrameStampMonitor, ALoopingBagRestarts)
{
  FrameStampMonitor monitor;
  for (int i = 0; i < 5; ++i) monitor.check(10.0 + i * 0.1);
  // Far back: at once.
  const StampCheck far = monitor.check(1.0);
  EXPECT_EQ(far.verdict, StampVerdict::Restart);
  EXPECT_TRUE(far.accept);
  EXPECT_EQ(monitor.check(1.1).verdict, StampVerdict::Ok);
  // A short bag looping: a little back twice in a row.
  for (int i = 2; i < 6; ++i) monitor.check(1.0 + i * 0.1);
  EXPECT_EQ(monitor.check(1.1).verdict, StampVerdict::OutOfOrder);
  EXPECT_EQ(monitor.check(1.2).verdict, StampVerdict::Restart);
}

TEST(FrameStampMonitor, ReportsDroppedFramesAndLongGaps)
{
  FrameStampMonitor monitor;
  for (int i = 0; i < 10; ++i) monitor.check(10.0 + i * 0.1);
  const StampCheck gap = monitor.check(10.9 + 0.5);
  EXPECT_EQ(gap.verdict, StampVerdict::FramesDropped);
  EXPECT_TRUE(gap.accept);
  EXPECT_EQ(gap.dropped, 4);
  const StampCheck jump = monitor.check(10.9 + 0.5 + 600.0);
  EXPECT_EQ(jump.verdict, StampVerdict::LongGap);
  EXPECT_TRUE(jump.accept);
  EXPECT_NE(jump.reason.find("600.000 s"), std::string::npos) << jump.reason;
}

TEST(BodyTwist, IsTheMotionInTheBodyFrame)
{
  // The body faces +y in the odom frame (turned 90 deg about z) and drives forward (its +x) at
  // 0.5 m/s while turning left at 0.2 rad/s.
  Isometry previous = Isometry::Identity();
  previous.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  previous.translation() = Eigen::Vector3d(1.0, 2.0, 0.0);
  const double dt = 0.1;
  Isometry step = Isometry::Identity();
  step.translation() = Eigen::Vector3d(0.05, 0.0, 0.0);
  step.linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Isometry current = previous * step;
  BodyTwist twist;
  ASSERT_TRUE(bodyTwist(previous, current, dt, &twist));
  EXPECT_NEAR(twist.linear.x(), 0.5, 0.01);
  EXPECT_NEAR(twist.linear.y(), -0.005, 0.01);  // the step's offset seen from the turned body
  EXPECT_NEAR(twist.linear.z(), 0.0, 1e-9);
  EXPECT_NEAR(twist.angular.z(), 0.2, 1e-9);
  EXPECT_NEAR(twist.angular.head<2>().norm(), 0.0, 1e-9);
  EXPECT_FALSE(bodyTwist(previous, current, 0.0, &twist));
  EXPECT_FALSE(bodyTwist(previous, current, -1.0, &twist));
  EXPECT_EQ(twist.linear.norm(), 0.0);
}

TEST(TwistEstimator, KnowsTheTwistOnlyBetweenTrackedFrames)
{
  TwistEstimator estimator(1.0);
  BodyTwist twist;
  Isometry pose = Isometry::Identity();
  EXPECT_FALSE(estimator.update(1.0, pose, true, &twist)) << "no previous frame";
  pose.translation().x() = 0.1;
  EXPECT_TRUE(estimator.update(1.1, pose, true, &twist));
  EXPECT_NEAR(twist.linear.x(), 1.0, 1e-9);
  EXPECT_FALSE(estimator.update(1.2, pose, false, &twist)) << "a lost frame";
  pose.translation().x() = 0.3;
  EXPECT_FALSE(estimator.update(1.3, pose, true, &twist)) << "after a lost frame";
  pose.translation().x() = 0.4;
  EXPECT_TRUE(estimator.update(1.4, pose, true, &twist));
  EXPECT_FALSE(estimator.update(601.4, pose, true, &twist)) << "ten minutes later";
  estimator.reset();
  EXPECT_FALSE(estimator.update(601.5, pose, true, &twist)) << "after a reset";
}

TEST(Odometry, RejectsNonFiniteAndHugePoints)
{
  auto cloud = std::make_shared<CloudNormal>();
  for (int i = 0; i < 100; ++i)
  {
    PointNormal p;
    p.x = 0.01f * i;
    p.y = 0.0f;
    p.z = 1.0f;
    p.normal_x = p.normal_y = 0.0f;
    p.normal_z = -1.0f;
    cloud->push_back(p);
  }
  for (const auto& spoil : {std::numeric_limits<float>::infinity(), std::nanf(""), 1e6f})
  {
    Odometry odometry{OdometrySettings()};
    auto bad = std::make_shared<CloudNormal>(*cloud);
    bad->points[50].x = spoil;
    OdometryFrame frame;
    frame.stamp = 1.0;
    frame.cloud = bad;
    const OdometryUpdate update = odometry.track(frame);
    EXPECT_FALSE(update.tracked) << spoil;
    EXPECT_FALSE(update.keyframe) << spoil;
    EXPECT_FALSE(update.reason.empty());
  }
  auto bad_normal = std::make_shared<CloudNormal>(*cloud);
  bad_normal->points[3].normal_y = std::nanf("");
  Odometry odometry{OdometrySettings()};
  OdometryFrame frame;
  frame.stamp = 1.0;
  frame.cloud = bad_normal;
  EXPECT_NE(odometry.track(frame).reason.find("1 points with a non-finite normal"), std::string::npos);
  frame.cloud = cloud;
  EXPECT_TRUE(odometry.track(frame).tracked) << "a good first frame after the bad one";
}

TEST(Odometry, ThresholdsChangeBetweenFrames)
{
  OdometrySettings settings;
  Odometry odometry(settings);
  settings.max_translation = 0.05;
  settings.max_lost_frames = 7;
  settings.icp.max_iterations = 1;  // not a threshold: kept
  odometry.setThresholds(settings);
  EXPECT_EQ(odometry.settings().max_translation, 0.05);
  EXPECT_EQ(odometry.settings().max_lost_frames, 7);
  EXPECT_EQ(odometry.settings().icp.max_iterations, OdometrySettings().icp.max_iterations);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
