#pragma once
/// Iterative closest point registration: point-to-plane and plane-to-plane (generalized ICP).
#include <memory>
#include <string>
#include <vector>

#include <kinect_mapping/registration_result.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
enum class IcpVariant
{
  PointToPlane,  ///< residual along the target normal
  Generalized    ///< plane-to-plane: both normals shape the residual's covariance
};

/// "point_to_plane" | "generalized".
bool parseIcpVariant(const std::string& name, IcpVariant* variant);
std::string toString(IcpVariant variant);

struct IcpSettings
{
  /// Plane-to-plane drifted about half as much as point-to-plane over the simulated loop.
  IcpVariant variant = IcpVariant::Generalized;
  /// Iterations per resolution level; a registration that needs more fails. At 30 the simulated
  /// Kinect's fastest turn at 10 Hz (9 deg a frame) lost frames that converge by 60; where every
  /// frame converges sooner (each simulated path at 30 Hz) the cap changes nothing.
  int max_iterations = 60;
  /// Correspondences farther apart are rejected. The bound starts at the maximum and shrinks each
  /// iteration towards the minimum (never below twice a level's voxel size).
  double max_correspondence_distance = 0.10;
  double min_correspondence_distance = 0.02;
  /// Correspondences whose normals differ by more than this (deg) are rejected: near an occlusion
  /// edge the nearest target point lies on another surface, and its plane pulls the estimate off.
  double max_normal_angle_deg = 45.0;
  /// Converged once an update moves less than this (m, rad). Much tighter and sensor noise keeps
  /// the inlier set, and so the estimate, jittering above the bound.
  double translation_tolerance = 5e-4;
  double rotation_tolerance_rad = 5e-4;
  /// Weight each source point by the inverse variance of a Kinect's depth noise at its depth (the
  /// source's z axis is the optical axis): noise grows with the square of depth, so far points
  /// would otherwise pull the estimate as hard as near ones.
  bool depth_noise_weighting = true;
  /// Scale of the Geman-McClure kernel on the residuals (m); 0 turns the kernel off.
  double robust_kernel_scale = 0.02;
  /// Coarse resolutions (voxel sizes, m) solved before the input resolution, coarsest first.
  /// None by default: between frames of a 30 Hz camera the motion is within the fine level's
  /// basin, and a coarse level of a noisy Kinect frame measured less accurate and slower.
  std::vector<double> coarse_levels;
  /// Below this smallest eigenvalue of the normalized normal matrix the result is degenerate.
  double degeneracy_threshold = 0.01;
  /// The target's planes are refitted over this radius (m) when it is prepared, with its points
  /// moved onto them; 0 keeps the cloud's own normals. Per-pixel normals of a Kinect frame are
  /// too noisy to register against, and a noisy target biases ICP towards its initial guess.
  /// 3 cm: with Kinect v1 noise (bench_accuracy, simulated loop) 0.52 cm ATE against 0.66 at 2.5 cm
  /// and 0.71 at 2 cm; 4 cm gains nothing more.
  double target_plane_radius = 0.03;
  /// At most this many source points, evenly spread over the cloud, take part at the input
  /// resolution (0 = all): a few thousand constrain a rigid motion as well as a hundred thousand.
  int max_source_points = 6000;
  /// Weight of the photometric term of colored ICP (Park, Zhou and Koltun, ICCV 2017) against the
  /// geometric one: the squared intensity residual (intensity (r + g + b) / 3 in [0, 1]) counts this
  /// many square metres of plane distance, in either variant; their sigma = 0.968 is about 0.033.
  /// It constrains the motion along a textured surface where geometry alone leaves it free; points
  /// without color (all zero) take no part. 0 turns it off, and the target's intensity gradients are
  /// then not computed. The degeneracy measure stays geometric.
  double photometric_weight = 0.0;
  /// Fewer inliers than this is a failure rather than a result.
  int min_inliers = 30;
  int num_threads = 2;
};

/// A target cloud with its search structures, built once and reused for many sources
/// (frame-to-keyframe odometry registers every frame against the same keyframe).
class IcpTarget
{
public:
  IcpTarget(CloudNormal::ConstPtr cloud, const IcpSettings& settings);
  ~IcpTarget();
  IcpTarget(const IcpTarget&) = delete;
  IcpTarget& operator=(const IcpTarget&) = delete;

  const CloudNormal::ConstPtr& cloud() const { return cloud_; }
  size_t size() const;

  struct Level;
  const std::vector<std::unique_ptr<Level>>& levels() const { return levels_; }

private:
  CloudNormal::ConstPtr cloud_;
  std::vector<std::unique_ptr<Level>> levels_;
};

/// A source taken by a rolling shutter (rolling_shutter.h) that was compensated along a predicted
/// motion: ICP moves its rows on along the motion its own estimate implies, from the previous
/// camera pose to the source's, so that the pose and the compensation agree.
struct SourceMotion
{
  /// The camera's previous pose in the target's frame, and the time from it to the source's stamp (s).
  Isometry T_target_previous = Isometry::Identity();
  double seconds = 0.0;
  /// The motion (T_previous_source, over `seconds`) the source was compensated along.
  Isometry compensated = Isometry::Identity();
  double readout_time = 0.0;
  CameraIntrinsics intrinsics;
};

/// Aligns `source` to a prepared target starting from `init_T_target_source`; with
/// `source_motion`, the source's rows follow the estimate (at the finest level).
RegistrationResult alignIcp(const IcpTarget& target, const CloudNormal& source,
                            const Isometry& init_T_target_source, const IcpSettings& settings,
                            const SourceMotion* source_motion = nullptr);

/// One-shot form that prepares the target itself.
RegistrationResult alignIcp(const CloudNormal::ConstPtr& target, const CloudNormal& source,
                            const Isometry& init_T_target_source, const IcpSettings& settings);
}  // namespace kinect_mapping
