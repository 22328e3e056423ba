#include <kinect_mapping/odometry.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>

#include <kinect_mapping/rolling_shutter.h>

namespace kinect_mapping
{
namespace
{
double rotationDeg(const Isometry& T)
{
  return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI;
}

// Why the cloud cannot be registered; empty when it can. The search grids key cells by integer
// coordinates, which a non-finite or huge point overflows.
std::string invalidPoints(const CloudNormal& cloud)
{
  size_t positions = 0, normals = 0, huge = 0;
  const float limit = static_cast<float>(kMaxFrameCoordinate);
  for (const PointNormal& p : cloud.points)
  {
    const Eigen::Vector3f position = p.getVector3fMap();
    if (!position.allFinite())
      ++positions;
    else if (position.cwiseAbs().maxCoeff() > limit)
      ++huge;
    if (!p.getNormalVector3fMap().allFinite()) ++normals;
  }
  std::string reason;
  const auto add = [&reason](size_t count, const std::string& what) {
    if (count == 0) return;
    reason += (reason.empty() ? "" : ", ") + std::to_string(count) + " points " + what;
  };
  add(positions, "with a non-finite position");
  add(huge, "farther than " + std::to_string(static_cast<int>(limit)) + " m from the camera");
  add(normals, "with a non-finite normal");
  return reason;
}
// A view is one plane when this fraction of its points lies within kPlaneThickness (m) of it.
constexpr double kMaxOnOnePlane = 0.9;
constexpr double kPlaneThickness = 0.05;
}  // namespace

bool constrainsEveryDirection(const CloudNormal::ConstPtr& cloud, const IcpSettings& settings)
{
  // One plane holding nearly every point (a wall, a floor) fixes three directions at most; noise
  // on its normals can hide that from the normal matrix, not from the points' own spread.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const PointNormal& p : cloud->points) mean += p.getVector3fMap().cast<double>();
  mean /= std::max<size_t>(cloud->size(), 1);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const PointNormal& p : cloud->points)
  {
    const Eigen::Vector3d d = p.getVector3fMap().cast<double>() - mean;
    covariance += d * d.transpose();
  }
  const Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvectors().col(0);
  size_t on_plane = 0;
  for (const PointNormal& p : cloud->points)
    on_plane += std::abs(normal.dot(p.getVector3fMap().cast<double>() - mean)) < kPlaneThickness;
  if (on_plane > kMaxOnOnePlane * cloud->size()) return false;
  // Registered to itself from the identity, ICP stops at once; its normal matrix there is the
  // view's own: a corridor leaves a direction free.
  return !alignIcp(cloud, *cloud, Isometry::Identity(), settings).degenerate;
}

Odometry::Odometry(const OdometrySettings& settings)
  : settings_(settings), local_model_(settings.local_model), stamps_(settings.stamps)
{
}

Odometry::~Odometry() = default;

void Odometry::setThresholds(const OdometrySettings& s)
{
  settings_.keyframe_translation = s.keyframe_translation;
  settings_.keyframe_rotation_deg = s.keyframe_rotation_deg;
  settings_.keyframe_min_fitness = s.keyframe_min_fitness;
  settings_.max_translation = s.max_translation;
  settings_.max_rotation_deg = s.max_rotation_deg;
  settings_.min_fitness = s.min_fitness;
  settings_.constant_velocity = s.constant_velocity;
  settings_.max_lost_frames = s.max_lost_frames;
  settings_.recover_with_fbr = s.recover_with_fbr;
}

void Odometry::reset(const Isometry& T_odom_camera)
{
  keyframe_.reset();
  keyframe_cloud_.reset();
  local_model_.clear();
  has_keyframe_ = false;
  velocity_ = Isometry::Identity();
  velocity_seconds_ = 0.0;
  lost_frames_ = 0;
  T_odom_camera_ = T_odom_camera;
  T_odom_keyframe_ = T_odom_camera;
}

void Odometry::setKeyframe(const OdometryFrame& frame)
{
  keyframe_cloud_ = frame.cloud;
  if (settings_.local_model.type == LocalModelType::Keyframe)
  {
    keyframe_ = std::make_unique<RegistrationTarget>(frame.cloud, frame.features, settings_.icp, settings_.verification);
  }
  else
  {
    local_model_.add(*frame.cloud, T_odom_camera_);
    keyframe_ = std::make_unique<RegistrationTarget>(local_model_.cloudIn(T_odom_camera_), frame.cloud, frame.features,
                                                     settings_.icp, settings_.verification);
  }
  T_odom_keyframe_ = T_odom_camera_;
  has_keyframe_ = true;
}

Isometry Odometry::predict(double stamp) const
{
  if (!settings_.constant_velocity || !(velocity_seconds_ > 0.0)) return T_odom_camera_;
  // The last motion per second, over the time since the last pose: frames dropped upstream or a
  // gap without usable depth leave more motion to predict than one frame's.
  const double seconds = std::clamp(stamp - pose_stamp_, 0.0, settings_.max_prediction_seconds);
  const double scale = seconds / velocity_seconds_;
  Eigen::AngleAxisd rotation(velocity_.linear());
  rotation.angle() *= scale;
  Isometry motion = Isometry::Identity();
  motion.linear() = rotation.toRotationMatrix();
  motion.translation() = scale * velocity_.translation();
  return orthonormalized(T_odom_camera_ * motion);
}

RegistrationResult Odometry::registerToKeyframe(const OdometryFrame& frame, const Isometry& guess,
                                                const SourceMotion* motion)
{
  if (settings_.method != RegistrationMethod::Icp && (!frame.features || !keyframe_->features))
  {
    RegistrationResult missing;
    missing.reason = "no features for " + toString(settings_.method);
    return missing;
  }
  return registerVerified(*keyframe_, *frame.cloud, frame.features.get(), &guess, settings_.method, settings_.icp,
                          settings_.fbr, settings_.verification, nullptr, motion);
}

RegistrationResult Odometry::recover(const OdometryFrame& frame, const Isometry& guess, const SourceMotion* motion)
{
  // fbr_icp's guesses failed ICP; the motion model's may not.
  if (settings_.method == RegistrationMethod::FbrIcp)
    return registerVerified(*keyframe_, *frame.cloud, nullptr, &guess, RegistrationMethod::Icp, settings_.icp,
                            settings_.fbr, settings_.verification, nullptr, motion);
  const auto start = std::chrono::steady_clock::now();
  if (!keyframe_->features)
    keyframe_->features = std::make_shared<FeatureSet>(computeFeatures(*keyframe_cloud_, settings_.features));
  const std::shared_ptr<const FeatureSet> features =
      frame.features ? frame.features : std::make_shared<FeatureSet>(computeFeatures(*frame.cloud, settings_.features));
  const double features_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  // No fallback to the guess: ICP from it is what just failed.
  RegistrationResult refined = registerVerified(*keyframe_, *frame.cloud, features.get(), nullptr,
                                                RegistrationMethod::FbrIcp, settings_.icp, settings_.fbr,
                                                settings_.verification, nullptr, motion);
  refined.time_ms += features_ms;
  return refined;
}

std::string Odometry::rejection(const RegistrationResult& r) const
{
  const Isometry T_odom_frame = orthonormalized(T_odom_keyframe_ * r.T_target_source);
  const Isometry step = orthonormalized(T_odom_camera_.inverse() * T_odom_frame);
  if (!r.converged) return r.reason.empty() ? "registration did not converge" : r.reason;
  if (r.degenerate) return "degenerate geometry (smallest eigenvalue " + std::to_string(r.min_eigenvalue) + ")";
  if (settings_.method != RegistrationMethod::Fbr && r.fitness < settings_.min_fitness)
    return "fitness " + std::to_string(r.fitness) + " below " + std::to_string(settings_.min_fitness);
  if (step.translation().norm() > settings_.max_translation || rotationDeg(step) > settings_.max_rotation_deg)
    return "jump of " + std::to_string(step.translation().norm()) + " m, " + std::to_string(rotationDeg(step)) +
           " deg in one frame";
  return "";
}

OdometryUpdate Odometry::track(const OdometryFrame& frame)
{
  OdometryUpdate update;
  update.T_odom_camera = T_odom_camera_;
  update.cloud = frame.cloud;
  if (!frame.cloud || frame.cloud->empty())
  {
    update.reason = "empty cloud";
    return update;
  }
  update.reason = invalidPoints(*frame.cloud);
  if (!update.reason.empty()) return update;
  // After the content checks: a frame that is not used leaves no mark on the stamps.
  update.stamp_check = stamps_.check(frame.stamp);
  if (!update.stamp_check.accept)
  {
    update.dropped = true;
    update.reason = update.stamp_check.reason;
    return update;
  }
  if (update.stamp_check.verdict == StampVerdict::Restart && has_keyframe_)
  {
    reset();
    update.restarted = true;
    update.T_odom_camera = T_odom_camera_;
  }
  if (!has_keyframe_)
  {
    pose_stamp_ = frame.stamp;
    setKeyframe(frame);
    update.tracked = update.keyframe = true;
    update.registration.converged = true;
    update.registration.fitness = 1.0;
    return update;
  }

  const Isometry predicted = predict(frame.stamp);
  const Isometry guess = orthonormalized(T_odom_keyframe_.inverse() * predicted);
  // A rolling shutter: the frame is registered compensated along the predicted motion, and ICP
  // moves its rows on along the motion its estimate implies; the keyframe and the published cloud
  // are compensated along the motion found.
  const double seconds = frame.stamp - pose_stamp_;
  const bool compensate = settings_.readout_time > 0.0 && frame.intrinsics.valid() && seconds > 0.0 &&
                          seconds <= settings_.max_prediction_seconds;
  SourceMotion motion;
  OdometryFrame compensated;
  if (compensate)
  {
    motion.T_target_previous = orthonormalized(T_odom_keyframe_.inverse() * T_odom_camera_);
    motion.seconds = seconds;
    motion.compensated = orthonormalized(T_odom_camera_.inverse() * predicted);
    motion.readout_time = settings_.readout_time;
    motion.intrinsics = frame.intrinsics;
    compensated = frame;
    compensated.cloud =
        compensateRollingShutter(*frame.cloud, frame.intrinsics, settings_.readout_time, motion.compensated, seconds);
  }
  update.cloud = compensate ? compensated.cloud : frame.cloud;
  return trackFrom(frame, compensate ? compensated : frame, compensate ? &motion : nullptr, predicted, guess,
                   std::move(update));
}

OdometryUpdate Odometry::trackFrom(const OdometryFrame& measured, const OdometryFrame& frame,
                                   const SourceMotion* motion, const Isometry& predicted, const Isometry& guess,
                                   OdometryUpdate update)
{
  update.registration = registerToKeyframe(frame, guess, motion);
  update.reason = rejection(update.registration);
  if (!update.reason.empty() && settings_.recover_with_fbr && settings_.method != RegistrationMethod::Fbr)
  {
    RegistrationResult retry = recover(frame, guess, motion);
    const std::string retry_reason = rejection(retry);
    if (retry_reason.empty())
    {
      retry.time_ms += update.registration.time_ms;
      update.registration = retry;
      update.recovered = true;
      update.reason.clear();
    }
    else
    {
      update.registration.time_ms += retry.time_ms;
      update.reason += "; the retry failed too: " + retry_reason;
    }
  }
  const RegistrationResult& r = update.registration;
  const Isometry T_odom_frame = orthonormalized(T_odom_keyframe_ * r.T_target_source);
  const Isometry step = orthonormalized(T_odom_camera_.inverse() * T_odom_frame);
  if (!update.reason.empty() && r.converged && r.degenerate && settings_.constant_velocity)
  {
    // Through a view that cannot constrain every direction (a wall), dead-reckon on the last
    // motion rather than trust a registration that may have slid; the frame is not mapped.
    T_odom_camera_ = predicted;
    pose_stamp_ = frame.stamp;
    update.T_odom_camera = predicted;
    update.reason += "; pose predicted from the last motion";
    return update;
  }
  if (!update.reason.empty())
  {
    // A lost frame says nothing about the motion; predicting from stale velocity would drift.
    velocity_ = Isometry::Identity();
    velocity_seconds_ = 0.0;
    // A view that cannot fix every direction (a blank wall) would be a keyframe the next frames
    // slide on: the odometry stays lost until a frame that can.
    if (++lost_frames_ >= settings_.max_lost_frames && constrainsEveryDirection(frame.cloud, settings_.icp))
    {
      // The restart's pose is a guess: the model of the views before would hold it there.
      local_model_.clear();
      setKeyframe(frame);
      update.keyframe = true;
      update.reason += "; lost for " + std::to_string(lost_frames_) + " frames, restarting from this frame";
      lost_frames_ = 0;
    }
    return update;
  }
  lost_frames_ = 0;
  OdometryFrame moved;
  if (motion)
  {
    moved = frame;
    moved.cloud =
        compensateRollingShutter(*measured.cloud, measured.intrinsics, motion->readout_time, step, motion->seconds);
    update.cloud = moved.cloud;
  }
  const OdometryFrame& tracked = motion ? moved : frame;

  velocity_ = step;
  velocity_seconds_ = frame.stamp - pose_stamp_;
  T_odom_camera_ = T_odom_frame;
  pose_stamp_ = frame.stamp;
  update.tracked = true;
  update.T_odom_camera = T_odom_camera_;

  const Isometry from_keyframe = r.T_target_source;
  const bool overlap_low = settings_.method != RegistrationMethod::Fbr && r.fitness < settings_.keyframe_min_fitness;
  if (from_keyframe.translation().norm() > settings_.keyframe_translation ||
      rotationDeg(from_keyframe) > settings_.keyframe_rotation_deg || overlap_low)
  {
    setKeyframe(tracked);
    update.keyframe = true;
  }
  return update;
}
}  // namespace kinect_mapping
