#pragma once
/// The odometry's local model: what each frame is registered against, built from the recent
/// keyframes instead of the newest one alone, so that depth noise averages out and a keyframe
/// change does not start from one noisy view.
#include <cstddef>
#include <deque>
#include <string>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
enum class LocalModelType
{
  Keyframe,  ///< the newest keyframe's cloud alone
  Window,    ///< the points of the recent keyframes, side by side
  Fused      ///< the points of the recent keyframes averaged per voxel (position, normal and color)
};

/// "keyframe" | "window" | "fused".
bool parseLocalModelType(const std::string& name, LocalModelType* type);
std::string toString(LocalModelType type);

struct LocalModelSettings
{
  LocalModelType type = LocalModelType::Fused;
  /// A target is fused from at most this many keyframes: the newest and, of the others with
  /// points in its view, those whose camera faces most nearly the same way.
  int keyframes = 5;
  /// The model keeps at most this many keyframes to choose them from, the newest last: a camera
  /// that turns back to a view finds that view's keyframes again instead of only its recent ones.
  int kept_keyframes = 5;
  /// Keyframes whose camera is farther than this from the newest one's (m) leave the model; 0
  /// keeps every one of the `kept_keyframes`.
  double max_distance = 2.0;
  /// The voxel edge of fused (m): the chain's downsampling resolution.
  double voxel_size = 0.01;
  /// Points farther than this angle (deg) outside the newest keyframe's field of view are left
  /// out of cloudIn(): the next frames, until the next keyframe, see little beyond it. 90 keeps
  /// everything in front of the camera.
  double view_margin_deg = 10.0;
  /// fused weighs each point by the inverse variance of a Kinect's depth noise at the depth it was
  /// measured from (as icp/depth_noise_weighting weighs the source): a surface seen from 1 m and
  /// from 3 m lies where the near view put it.
  bool depth_noise_weighting = true;
};

/// The recent keyframes in the odometry frame. Memory is bounded by `kept_keyframes` clouds.
class LocalModel
{
public:
  explicit LocalModel(const LocalModelSettings& settings);

  /// Forgets every keyframe (after a restart the poses before are of no use).
  void clear();
  /// Adds a keyframe: its cloud in the camera frame and the camera's pose; drops the keyframes
  /// beyond the settings' bounds.
  void add(const CloudNormal& cloud, const Isometry& T_odom_camera);
  /// The model in the frame of the camera at `T_odom_camera`, from the newest keyframe and the
  /// others chosen as `keyframes` says, without the points behind it or beyond the newest
  /// keyframe's field of view widened by `view_margin_deg`.
  CloudNormal::Ptr cloudIn(const Isometry& T_odom_camera) const;

  size_t keyframes() const { return keyframes_.size(); }
  /// Memory held by the keyframes' points (an estimate).
  size_t bytes() const;
  const LocalModelSettings& settings() const { return settings_; }

private:
  struct Keyframe
  {
    Isometry T_odom_camera;
    CloudNormal points;  // in the odometry frame
    std::vector<float> weights;  // of each point in fused, from the depth it was measured at
    Eigen::AlignedBox3f bounds;  // of the points, in the odometry frame
  };
  LocalModelSettings settings_;
  std::deque<Keyframe> keyframes_;
  // The newest keyframe's field of view: the largest |x| / z and |y| / z of its points.
  float view_tan_x_ = 0.f, view_tan_y_ = 0.f;
};
}  // namespace kinect_mapping
