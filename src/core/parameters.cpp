#include <kinect_mapping/parameters.h>

#include <kinect_mapping/depth_correction.h>

namespace kinect_mapping
{
namespace
{
// Reads `name` into `value` if set; an out-of-range value is reported and the default kept.
template <typename T>
void read(const ParameterSource& source, const std::string& name, T* value, T min, T max,
          std::vector<std::string>* problems)
{
  T candidate = *value;
  if (!source.get(name, &candidate)) return;
  if (!(candidate >= min && candidate <= max))
  {
    problems->push_back("parameter " + name + " = " + std::to_string(candidate) + " is outside [" +
                        std::to_string(min) + ", " + std::to_string(max) + "]: using " + std::to_string(*value));
    return;
  }
  *value = candidate;
}

void read(const ParameterSource& source, const std::string& name, bool* value) { source.get(name, value); }

// A renamed parameter: `former_name` is still read when `name` is not set, so that configurations
// written before the rename keep working.
template <typename T>
void readRenamed(const ParameterSource& source, const std::string& name, const std::string& former_name, T* value,
                 T min, T max, std::vector<std::string>* problems)
{
  T probe = *value;
  read(source, source.get(name, &probe) ? name : former_name, value, min, max, problems);
}

template <typename Enum, typename Parse>
void readEnum(const ParameterSource& source, const std::string& name, Enum* value, Parse parse,
              const std::string& choices, std::vector<std::string>* problems)
{
  std::string text;
  if (!source.get(name, &text)) return;
  if (!parse(text, value))
    problems->push_back("parameter " + name + " = '" + text + "' is not one of " + choices);
}

// The two ends of a range, read already: a minimum not below the maximum would turn every reading
// away (an empty cloud, and nothing to say why), so both are reported and set back to what they
// were before the read.
void checkRange(const std::string& min_name, double* min, double min_before, const std::string& max_name,
                double* max, double max_before, std::vector<std::string>* problems)
{
  if (*min < *max) return;
  problems->push_back("parameters " + min_name + " = " + std::to_string(*min) + " and " + max_name + " = " +
                      std::to_string(*max) + " are not a range (" + min_name + " must be below " + max_name +
                      "): using " + std::to_string(min_before) + " and " + std::to_string(max_before));
  *min = min_before;
  *max = max_before;
}

constexpr double kHuge = 1e9;
}  // namespace

std::vector<std::string> readDepthToCloudSettings(const ParameterSource& source, DepthToCloudSettings* s)
{
  std::vector<std::string> problems;
  const DepthToCloudSettings before = *s;
  read(source, "min_depth", &s->min_depth, 0.0, kHuge, &problems);
  read(source, "max_depth", &s->max_depth, 0.0, kHuge, &problems);
  checkRange("min_depth", &s->min_depth, before.min_depth, "max_depth", &s->max_depth, before.max_depth, &problems);
  read(source, "num_threads", &s->num_threads, 1, 256, &problems);
  std::string correction_file = s->depth_correction;
  // Read once: a source without the name (a reconfigure of the depth range) keeps the table.
  if (source.get("depth_correction", &correction_file) &&
      (correction_file != s->depth_correction || (!correction_file.empty() && !s->depth_correction_table)))
  {
    DepthCorrection correction;
    std::string error;
    if (correction_file.empty())
    {
      s->depth_correction.clear();
      s->depth_correction_table.reset();
    }
    else if (readDepthCorrection(correction_file, &correction, &error))
    {
      s->depth_correction = correction_file;
      s->depth_correction_table = makeDepthCorrectionTable(correction);
    }
    else
    {
      const std::string outcome =
          s->depth_correction_table ? ": keeping " + s->depth_correction : ": the depth is used uncorrected";
      problems.push_back("parameter depth_correction: " + error + outcome);
    }
  }
  return problems;
}

std::vector<std::string> readDownsampleSettings(const ParameterSource& source, DownsampleSettings* s)
{
  std::vector<std::string> problems;
  const DownsampleSettings before = *s;
  readRenamed(source, "voxel_size", "leaf_size", &s->voxel_size, 1e-4, 10.0, &problems);
  read(source, "min_range", &s->min_range, 0.0, kHuge, &problems);
  read(source, "max_range", &s->max_range, 0.0, kHuge, &problems);
  checkRange("min_range", &s->min_range, before.min_range, "max_range", &s->max_range, before.max_range, &problems);
  read(source, "min_points_per_voxel", &s->min_points_per_voxel, 1, 1000000, &problems);
  read(source, "num_threads", &s->num_threads, 1, 256, &problems);
  read(source, "pixel_stride", &s->pixel_stride, 1, 16, &problems);
  return problems;
}

std::vector<std::string> readNormalSettings(const ParameterSource& source, NormalSettings* s)
{
  std::vector<std::string> problems;
  read(source, "normal_radius", &s->radius, 1e-4, 10.0, &problems);
  read(source, "normal_min_neighbours", &s->min_neighbours, 3, 1000, &problems);
  read(source, "num_threads", &s->num_threads, 1, 256, &problems);
  return problems;
}

std::vector<std::string> readOrganizedNormalSettings(const ParameterSource& source, OrganizedNormalSettings* s)
{
  std::vector<std::string> problems;
  read(source, "normal_pixel_step", &s->pixel_step, 1, 100, &problems);
  read(source, "normal_max_depth_change", &s->max_depth_change, 0.0, 10.0, &problems);
  return problems;
}

std::vector<std::string> readFeatureSettings(const ParameterSource& source, FeatureSettings* s)
{
  std::vector<std::string> problems;
  readEnum(source, "keypoint_type", &s->keypoint_type, parseKeypointType, "narf | iss | uniform", &problems);
  readEnum(source, "descriptor_type", &s->descriptor_type, parseDescriptorType, "fpfh | pfh | narf", &problems);
  readRenamed(source, "voxel_size", "leaf_size", &s->voxel_size, 1e-4, 10.0, &problems);
  read(source, "keypoint_radius", &s->keypoint_radius, 0.0, 10.0, &problems);
  read(source, "descriptor_radius", &s->descriptor_radius, 0.0, 10.0, &problems);
  read(source, "descriptor_spacing", &s->descriptor_spacing, 0.0, 10.0, &problems);
  read(source, "normal_radius", &s->normal_radius, 0.0, 10.0, &problems);
  read(source, "max_keypoints", &s->max_keypoints, 0, 100000000, &problems);
  read(source, "num_threads", &s->num_threads, 1, 256, &problems);
  return problems;
}

namespace
{
// verification/... of a section: the odometry's, and loop closure's own where it sets them.
void readVerificationSettings(const ParameterSource& source, VerificationSettings* v, std::vector<std::string>* problems)
{
  read(source, "verification/enabled", &v->enabled);
  read(source, "verification/overlap_distance", &v->overlap_distance, 1e-4, 10.0, problems);
  read(source, "verification/min_overlap", &v->min_overlap, 0.0, 1.0, problems);
  read(source, "verification/free_space_margin", &v->free_space_margin, 0.0, 10.0, problems);
  read(source, "verification/max_free_space", &v->max_free_space, 0.0, 1.0, problems);
  read(source, "verification/min_visible_points", &v->min_visible_points, 0, 100000000, problems);
  read(source, "verification/ambiguity_ratio", &v->ambiguity_ratio, 0.0, 1.0, problems);
}
}  // namespace

std::vector<std::string> readOdometrySettings(const ParameterSource& source, OdometrySettings* s)
{
  std::vector<std::string> problems;
  readEnum(source, "method", &s->method, parseRegistrationMethod, "icp | fbr | fbr_icp", &problems);
  read(source, "keyframe_translation", &s->keyframe_translation, 0.0, kHuge, &problems);
  read(source, "keyframe_rotation_deg", &s->keyframe_rotation_deg, 0.0, 360.0, &problems);
  read(source, "keyframe_min_fitness", &s->keyframe_min_fitness, 0.0, 1.0, &problems);
  read(source, "max_translation", &s->max_translation, 0.0, kHuge, &problems);
  read(source, "max_rotation_deg", &s->max_rotation_deg, 0.0, 360.0, &problems);
  read(source, "min_fitness", &s->min_fitness, 0.0, 1.0, &problems);
  read(source, "constant_velocity", &s->constant_velocity);
  read(source, "max_prediction_seconds", &s->max_prediction_seconds, 0.0, 60.0, &problems);
  read(source, "max_lost_frames", &s->max_lost_frames, 1, 1000000, &problems);
  read(source, "recover_with_fbr", &s->recover_with_fbr);
  read(source, "readout_time", &s->readout_time, 0.0, 1.0, &problems);

  IcpSettings& icp = s->icp;
  readEnum(source, "icp/variant", &icp.variant, parseIcpVariant, "point_to_plane | generalized", &problems);
  read(source, "icp/max_iterations", &icp.max_iterations, 1, 10000, &problems);
  read(source, "icp/max_correspondence_distance", &icp.max_correspondence_distance, 1e-4, kHuge, &problems);
  read(source, "icp/min_correspondence_distance", &icp.min_correspondence_distance, 1e-4, kHuge, &problems);
  read(source, "icp/max_normal_angle_deg", &icp.max_normal_angle_deg, 0.0, 180.0, &problems);
  read(source, "icp/translation_tolerance", &icp.translation_tolerance, 0.0, 1.0, &problems);
  readRenamed(source, "icp/rotation_tolerance_rad", "icp/rotation_tolerance", &icp.rotation_tolerance_rad, 0.0, 1.0,
              &problems);
  read(source, "icp/depth_noise_weighting", &icp.depth_noise_weighting);
  read(source, "icp/robust_kernel_scale", &icp.robust_kernel_scale, 0.0, kHuge, &problems);
  read(source, "icp/degeneracy_threshold", &icp.degeneracy_threshold, 0.0, 1.0, &problems);
  read(source, "icp/min_inliers", &icp.min_inliers, 0, 100000000, &problems);
  read(source, "icp/target_plane_radius", &icp.target_plane_radius, 0.0, 10.0, &problems);
  read(source, "icp/max_source_points", &icp.max_source_points, 0, 100000000, &problems);
  read(source, "icp/photometric_weight", &icp.photometric_weight, 0.0, kHuge, &problems);
  read(source, "num_threads", &icp.num_threads, 1, 256, &problems);
  std::vector<double> levels;
  if (source.get("icp/coarse_levels", &levels))
  {
    bool valid = true;
    for (double level : levels) valid = valid && level > 0.0 && level < 10.0;
    if (valid) icp.coarse_levels = levels;
    else problems.emplace_back("parameter icp/coarse_levels must list voxel sizes in (0, 10) m");
  }

  FbrSettings& fbr = s->fbr;
  read(source, "fbr/mutual_check", &fbr.mutual_check);
  read(source, "fbr/ratio_test", &fbr.ratio_test, 0.0, 1.0, &problems);
  read(source, "fbr/ransac_iterations", &fbr.ransac_iterations, 1, 100000000, &problems);
  read(source, "fbr/confidence", &fbr.confidence, 0.0, 1.0, &problems);
  read(source, "fbr/inlier_distance", &fbr.inlier_distance, 0.0, kHuge, &problems);
  read(source, "fbr/edge_length_similarity", &fbr.edge_length_similarity, 0.0, 1.0, &problems);
  read(source, "fbr/min_inliers", &fbr.min_inliers, 3, 100000000, &problems);
  read(source, "fbr/refine_iterations", &fbr.refine_iterations, 0, 1000, &problems);
  read(source, "fbr/hypotheses", &fbr.hypotheses, 1, 100, &problems);
  readRenamed(source, "voxel_size", "leaf_size", &fbr.voxel_size, 1e-4, 10.0, &problems);
  fbr.num_threads = icp.num_threads;

  readVerificationSettings(source, &s->verification, &problems);
  LocalModelSettings& model = s->local_model;
  readEnum(source, "local_model/type", &model.type, parseLocalModelType, "keyframe | window | fused", &problems);
  read(source, "local_model/keyframes", &model.keyframes, 1, 1000, &problems);
  read(source, "local_model/kept_keyframes", &model.kept_keyframes, 1, 1000, &problems);
  read(source, "local_model/max_distance", &model.max_distance, 0.0, kHuge, &problems);
  read(source, "local_model/view_margin_deg", &model.view_margin_deg, 0.0, 90.0, &problems);
  read(source, "local_model/depth_noise_weighting", &model.depth_noise_weighting);
  model.voxel_size = fbr.voxel_size;
  // The recovery's features, when the chain computes none: the defaults at the cloud's resolution.
  s->features.voxel_size = fbr.voxel_size;
  s->features.num_threads = icp.num_threads;
  return problems;
}

std::vector<std::string> readVoxelMapSettings(const ParameterSource& source, VoxelMapSettings* s)
{
  std::vector<std::string> problems;
  readRenamed(source, "voxel_size", "leaf_size", &s->voxel_size, 1e-4, 10.0, &problems);
  read(source, "min_hits", &s->min_hits, 1, 1000000, &problems);
  read(source, "prune_after_keyframes", &s->prune_after_keyframes, 0, 1000000, &problems);
  read(source, "revisit_radius", &s->revisit_radius, 0.0, kHuge, &problems);
  read(source, "revisit_max_angle_deg", &s->revisit_max_angle_deg, 0.0, 180.0, &problems);
  read(source, "revisit_min_overlap", &s->revisit_min_overlap, 0.0, 2.0, &problems);
  read(source, "revisit_cell", &s->revisit_cell, 1e-4, 10.0, &problems);
  read(source, "rebuild_tolerance", &s->rebuild_tolerance, 0.0, kHuge, &problems);
  return problems;
}

std::vector<std::string> readLoopClosureSettings(const ParameterSource& source, LoopClosureSettings* s)
{
  std::vector<std::string> problems;
  read(source, "enabled", &s->enabled);
  read(source, "candidate_radius", &s->candidate_radius, 0.0, kHuge, &problems);
  read(source, "candidate_max_angle_deg", &s->candidate_max_angle_deg, 0.0, 180.0, &problems);
  read(source, "min_keyframe_separation", &s->min_keyframe_separation, 1, 1000000, &problems);
  read(source, "max_candidates", &s->max_candidates, 0, 1000, &problems);
  read(source, "min_fbr_inliers", &s->min_fbr_inliers, 3, 100000000, &problems);
  read(source, "min_fitness", &s->min_fitness, 0.0, 1.0, &problems);
  read(source, "min_inliers", &s->min_inliers, 0, 100000000, &problems);
  read(source, "max_rms", &s->max_rms, 0.0, kHuge, &problems);
  read(source, "max_correction", &s->max_correction, 0.0, kHuge, &problems);
  read(source, "max_correction_deg", &s->max_correction_deg, 0.0, 180.0, &problems);
  read(source, "odometry_translation_sigma", &s->odometry_translation_sigma, 1e-6, kHuge, &problems);
  read(source, "odometry_rotation_sigma_deg", &s->odometry_rotation_sigma_deg, 1e-6, 180.0, &problems);
  read(source, "loop_translation_sigma", &s->loop_translation_sigma, 1e-6, kHuge, &problems);
  read(source, "loop_rotation_sigma_deg", &s->loop_rotation_sigma_deg, 1e-6, 180.0, &problems);
  read(source, "lost_translation_sigma", &s->lost_translation_sigma, 1e-6, kHuge, &problems);
  read(source, "lost_rotation_sigma_deg", &s->lost_rotation_sigma_deg, 1e-6, 180.0, &problems);
  read(source, "revisit_loop_interval", &s->revisit_loop_interval, 1, 1000000, &problems);
  read(source, "max_relocalization_keyframes", &s->max_relocalization_keyframes, 0, 1000000, &problems);
  read(source, "relocalization_radius", &s->relocalization_radius, 0.0, kHuge, &problems);
  read(source, "relocalization_max_angle_deg", &s->relocalization_max_angle_deg, 0.0, 180.0, &problems);
  read(source, "relocalization_max_candidates", &s->relocalization_max_candidates, 0, 1000, &problems);
  read(source, "max_iterations", &s->max_iterations, 1, 10000, &problems);
  readVerificationSettings(source, &s->verification, &problems);
  // Verification registers clouds of the chain's resolution, described as the Features nodelet does.
  double voxel_size = s->fbr.voxel_size;
  readRenamed(source, "voxel_size", "leaf_size", &voxel_size, 1e-4, 10.0, &problems);
  s->fbr.voxel_size = s->features.voxel_size = voxel_size;
  int threads = s->icp.num_threads;
  read(source, "num_threads", &threads, 1, 256, &problems);
  s->icp.num_threads = s->fbr.num_threads = s->features.num_threads = threads;
  return problems;
}
}  // namespace kinect_mapping
