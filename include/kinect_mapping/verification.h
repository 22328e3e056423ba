#pragma once
/// Whether a registration is right, judged from the two clouds alone: how much of the source lands
/// on the target's surface, and how much lands in space that the other camera saw to be empty.
#include <memory>

#include <kinect_mapping/registration_result.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct VerificationSettings
{
  /// Off: no check; a registration that converged counts as verified.
  bool enabled = true;
  /// A source point overlaps the target when a target point lies this close to it (m).
  double overlap_distance = 0.03;
  /// Of the source points the target's camera could see, at least this fraction must overlap.
  double min_overlap = 0.5;
  /// A point lying farther in front of the other view's surface than this (m; at least four
  /// times the depth noise there) is in space that camera saw to be empty.
  double free_space_margin = 0.05;
  /// At most this fraction of the points a camera could see may lie in its empty space, in
  /// either direction (source seen by the target's camera, target seen by the source's).
  double max_free_space = 0.15;
  /// Fewer comparable points than this and the views share too little to judge: not verified.
  int min_visible_points = 100;
  /// Angular size of a cell of the views' depth images (rad of the tangent of the ray's angle).
  double visibility_cell = 0.01;
  /// At most this many points of each cloud are checked, spread evenly over it.
  int max_points = 1500;
  /// FBR: a second hypothesis more than 10 deg / 20 cm away from the best that scores this
  /// close to it (ratio of scores) makes the answer ambiguous: a repeated or symmetric scene.
  double ambiguity_ratio = 0.7;
};

/// A source cloud prepared once for checking many poses of it: the points to check and, for a view
/// seen from its origin, its depth image.
class VerificationSource
{
public:
  VerificationSource(const CloudNormal& cloud, const VerificationSettings& settings);
  ~VerificationSource();
  VerificationSource(const VerificationSource&) = delete;
  VerificationSource& operator=(const VerificationSource&) = delete;

  struct Data;
  const Data& data() const { return *data_; }

private:
  std::unique_ptr<Data> data_;
};

/// A target's search structures for verification, built once and reused for many sources.
class VerificationTarget
{
public:
  VerificationTarget(CloudNormal::ConstPtr cloud, const VerificationSettings& settings);
  ~VerificationTarget();
  VerificationTarget(const VerificationTarget&) = delete;
  VerificationTarget& operator=(const VerificationTarget&) = delete;

  struct Data;
  const Data& data() const { return *data_; }

private:
  std::unique_ptr<Data> data_;
};

/// Checks `T_target_source` against the two clouds (see Verification); fills `verified` and
/// `reason`, whatever `settings.enabled` says.
Verification verifyRegistration(const VerificationTarget& target, const VerificationSource& source,
                                const Isometry& T_target_source, const VerificationSettings& settings);

/// How well a pose explains the views, to choose between hypotheses: the overlapping points, less
/// five for each point in empty space (over a plain floor, many wrong poses keep most points on it).
double verificationScore(const Verification& verification);

/// With verification enabled, sets result->verification and, when it fails, makes the result a
/// failure with the verification's reason; disabled, leaves the result as it is.
void applyVerification(const VerificationTarget& target, const VerificationSource& source,
                       const VerificationSettings& settings, RegistrationResult* result);
}  // namespace kinect_mapping
