#pragma once
/// Frame-to-keyframe camera odometry with ICP, feature-based registration, or FBR followed by ICP.
#include <memory>
#include <string>

#include <kinect_mapping/fbr.h>
#include <kinect_mapping/frame_stamps.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/local_model.h>
#include <kinect_mapping/verified_registration.h>

namespace kinect_mapping
{
struct OdometrySettings
{
  RegistrationMethod method = RegistrationMethod::Icp;
  IcpSettings icp;
  FbrSettings fbr;
  /// The check every registration passes before the frame counts as tracked.
  VerificationSettings verification;
  /// A frame becomes the new keyframe once it is this far from the current one (m, deg) or
  /// overlaps it less than this (ICP fitness).
  /// Far apart: every keyframe change adds its registration error to the trajectory (on the
  /// simulated loop 0.10 m / 10 deg drifted 2.1%, 0.30 m / 20 deg 0.3%).
  double keyframe_translation = 0.30;
  double keyframe_rotation_deg = 20.0;
  double keyframe_min_fitness = 0.4;
  /// A registration that moves the camera more than this in one frame is rejected as a jump.
  double max_translation = 0.3;
  double max_rotation_deg = 30.0;
  /// A registration with a lower fitness is rejected.
  double min_fitness = 0.3;
  /// Predict each frame from the previous frame's motion, per second, carried over the time since
  /// the last pose but at most `max_prediction_seconds` (s).
  bool constant_velocity = true;
  double max_prediction_seconds = 1.0;
  /// After this many frames in a row fail against the keyframe, the current frame becomes the
  /// keyframe at the last good pose, so that tracking resumes (with a jump) instead of staying lost.
  /// (A frame that does not constrain every direction, constrainsEveryDirection, never becomes
  /// that keyframe: a blank wall would be one the next frames slide on.)
  int max_lost_frames = 3;
  /// When ICP fails a frame (no convergence, degenerate, a jump, too little overlap), retry with
  /// FBR against the keyframe and ICP from its result before giving up on the frame. With method
  /// icp the features are computed only then, with `features`; with fbr_icp the retry is ICP
  /// from the constant-velocity guess instead.
  bool recover_with_fbr = true;
  FeatureSettings features;
  /// What a frame is registered against: the keyframe alone or a model of the recent keyframes
  /// (the keyframe's own view still decides the verification and the features).
  LocalModelSettings local_model;
  /// The policy on the frames' stamps (frame_stamps.h), the same in the nodelet and map_bag.
  FrameStampSettings stamps;
  /// Rolling shutter: the depth image's rows are exposed one after another over this time (s),
  /// the middle row at the frame's stamp. Each point is moved to where the camera was at the
  /// stamp, along the motion from the previous frame that the registration finds, and the frame
  /// is mapped like that. 0 is a global shutter.
  double readout_time = 0.0;
};

/// Whether ICP against this view can fix all six directions of a pose: not when nine tenths of its
/// points lie on one plane (a blank wall, a bare floor) or its own normal matrix is degenerate by
/// settings.degeneracy_threshold (a corridor).
bool constrainsEveryDirection(const CloudNormal::ConstPtr& cloud, const IcpSettings& settings);

/// Coordinates farther than this from the camera (m) are not a depth camera's: a frame holding
/// one (or a non-finite point or normal) is rejected before it reaches the registration.
constexpr double kMaxFrameCoordinate = 1000.0;

/// One frame to track: the cloud in the camera frame, and its features for fbr and fbr_icp.
struct OdometryFrame
{
  double stamp = 0.0;
  CloudNormal::ConstPtr cloud;
  std::shared_ptr<const FeatureSet> features;
  /// The depth camera, which places each point in its image row for the rolling shutter
  /// (OdometrySettings::readout_time); a height of 0 is unknown, and nothing is compensated.
  CameraIntrinsics intrinsics{0, 0, 0.0, 0.0, 0.0, 0.0};
};

struct OdometryUpdate
{
  /// The pose was updated from this frame; otherwise it is the previous pose.
  bool tracked = false;
  /// The frame became the new keyframe.
  bool keyframe = false;
  /// Time went backwards (a looping bag): the odometry restarted at the identity.
  bool restarted = false;
  /// The frame was dropped for its stamp (0, the previous one's, or earlier than the previous
  /// one by at most stamps.max_reorder): nothing changed, `reason` says why.
  bool dropped = false;
  /// What the frame's stamp says; besides the drops, frames missing upstream, a long gap or a
  /// restart are worth a warning.
  StampCheck stamp_check;
  /// The first registration failed and the retry (recover_with_fbr) tracked the frame.
  bool recovered = false;
  /// The cloud that was registered, and that a keyframe keeps: the frame's own, or with the
  /// rolling shutter compensated a copy moved to the stamp's camera pose.
  CloudNormal::ConstPtr cloud;
  Isometry T_odom_camera = Isometry::Identity();
  /// The registration against the keyframe: T_target_source is T_keyframe_frame.
  RegistrationResult registration;
  /// Why the frame was not tracked.
  std::string reason;
};

class Odometry
{
public:
  explicit Odometry(const OdometrySettings& settings);
  ~Odometry();

  /// Registers the frame against the keyframe. Its stamp is checked first (FrameStampMonitor): a
  /// frame stamped 0, repeated or a little out of order is dropped, time going back further
  /// restarts the odometry at the identity.
  OdometryUpdate track(const OdometryFrame& frame);
  /// Forgets the keyframe and the motion; the next frame starts at `T_odom_camera`. The stamps
  /// seen stay: a frame older than the last one is still out of order.
  void reset(const Isometry& T_odom_camera = Isometry::Identity());

  const Isometry& pose() const { return T_odom_camera_; }
  const OdometrySettings& settings() const { return settings_; }
  /// Takes the thresholds of `settings` that are safe to change between frames (keyframe_*,
  /// max_translation, max_rotation_deg, min_fitness, constant_velocity, max_lost_frames,
  /// recover_with_fbr); the method, ICP, FBR and feature settings stay: the keyframe's search
  /// structures were built with them.
  void setThresholds(const OdometrySettings& settings);

private:
  void setKeyframe(const OdometryFrame& frame);
  RegistrationResult registerToKeyframe(const OdometryFrame& frame, const Isometry& guess_T_keyframe_frame,
                                        const SourceMotion* motion);
  /// track() from the registration on: `frame` is the `measured` one as registered (compensated
  /// along the predicted motion, `motion`, with a rolling shutter).
  OdometryUpdate trackFrom(const OdometryFrame& measured, const OdometryFrame& frame, const SourceMotion* motion,
                           const Isometry& predicted, const Isometry& guess, OdometryUpdate update);
  RegistrationResult recover(const OdometryFrame& frame, const Isometry& guess_T_keyframe_frame,
                             const SourceMotion* motion);
  /// Why `r` cannot be trusted as this frame's pose; empty when it can.
  std::string rejection(const RegistrationResult& r) const;
  /// The constant-velocity pose at `stamp`.
  Isometry predict(double stamp) const;

  OdometrySettings settings_;
  std::unique_ptr<RegistrationTarget> keyframe_;
  CloudNormal::ConstPtr keyframe_cloud_;  // the keyframe's own view
  LocalModel local_model_;
  Isometry T_odom_keyframe_ = Isometry::Identity();
  Isometry T_odom_camera_ = Isometry::Identity();
  Isometry velocity_ = Isometry::Identity();  // last frame's motion, T_previous_current
  double velocity_seconds_ = 0.0;              // the time that motion took; 0 = unknown
  double pose_stamp_ = 0.0;                    // stamp of T_odom_camera_
  FrameStampMonitor stamps_;
  bool has_keyframe_ = false;
  int lost_frames_ = 0;
};
}  // namespace kinect_mapping
