# Parameters of the mapping chain, one section per nodelet (the nodelet's name). map_bag reads the
# same file with --config. Every name is documented in docs/parameters.md. The chain's resolution,
# voxel_size, is set once (the anchor &voxel_size) and used by every section (*voxel_size).
depth_to_cloud:
  min_depth: 0.3            # m of depth (z along the optical axis); nearer readings become NaN
  max_depth: 8.0            # m of depth; farther readings become NaN
  depth_correction: ""      # this camera's depth correction file (calibrate_depth, from views of a flat wall); "" = none
  use_color: false          # color the cloud from rgb/image (registered to the depth image)
  max_color_delay: 0.02     # s; farthest color stamp from the depth stamp that is still used
  num_threads: 2            # the image's rows are split into this many parts, converted in parallel
  queue_size: 5

downsample:
  voxel_size: &voxel_size 0.01  # m; voxel grid edge (the paper: 0.005, 0.007, 0.01)
  min_range: 0.3            # m of range (Euclidean distance from the camera centre, not depth)
  max_range: 4.5            # m of range; Kinect v1 noise grows with the square of the distance
  min_points_per_voxel: 1
  num_threads: 2            # the image is split into this many parts, voxelized in parallel
  pixel_stride: 2           # every 2nd pixel and row where they are still less than a leaf apart; 1: every pixel (denser, ~2x slower voxel pass)
  normal_pixel_step: 2      # pixels between the image neighbours that span each normal
  normal_max_depth_change: 0.05  # fraction of depth; neighbours across a larger depth step are not used

features:
  voxel_size: *voxel_size   # m; the downsampling resolution, from which radii derive
  keypoint_type: uniform    # narf | iss | uniform
  descriptor_type: fpfh     # fpfh | pfh | narf
  keypoint_radius: 0.0      # m; 0 = derived from voxel_size
  descriptor_radius: 0.0    # m; 0 = derived from voxel_size
  descriptor_spacing: 0.0   # m; FPFH/PFH histograms from the cloud averaged over this; 0 = derived
  normal_radius: 0.0        # m; FPFH/PFH normals refitted over this; 0 = half the descriptor radius
  max_keypoints: 0          # uniform keypoints at most; 0 = derived from the descriptor type
  num_threads: 2

odometry:
  method: icp               # icp | fbr | fbr_icp
  voxel_size: *voxel_size   # m; the downsampling resolution (FBR's inlier distance derives from it)
  odom_frame: odom
  base_frame: base_link        # the odometry is of this frame, moved by the camera through its static tf mount
  publish_tf: true
  keyframe_translation: 0.30   # m
  keyframe_rotation_deg: 20.0
  keyframe_min_fitness: 0.4    # a frame overlapping the keyframe less becomes the keyframe
  max_translation: 0.3         # m per frame; more is rejected as a jump
  max_rotation_deg: 30.0       # per frame
  min_fitness: 0.3             # a registration with less is rejected
  constant_velocity: true
  max_prediction_seconds: 1.0  # the last motion is carried over at most this long a gap
  max_lost_frames: 3           # then the current frame becomes the keyframe at the last good pose
  recover_with_fbr: true       # a frame ICP fails is retried with FBR against the keyframe
  readout_time: 0.0            # s; a rolling shutter's row readout (a Kinect v1: 0.03) is compensated along the last motion; 0 = global shutter
  local_model:                 # what a frame is registered against (the keyframe's own view still verifies it)
    type: fused                # keyframe (the keyframe alone) | window (the recent keyframes' points) | fused (those, one mean point per voxel)
    keyframes: 5               # a target is fused from at most this many: the newest, and those in its view facing most nearly its way
    kept_keyframes: 5          # the keyframes kept to choose them from (memory: one keyframe cloud each); 20 for a camera turning back and forth at 30 Hz
    max_distance: 2.0          # m; keyframes farther from the newest leave it; 0 = no bound
    view_margin_deg: 10.0      # deg; what lies farther outside the newest keyframe's field of view is left out; 90 = nothing
    depth_noise_weighting: true  # fused: each view weighs by the inverse variance of Kinect depth noise at its depth
  num_threads: 2
  icp:
    variant: generalized       # point_to_plane | generalized
    max_iterations: 60                  # per resolution level; a frame that needs more is lost
    max_correspondence_distance: 0.10   # m, at the first iteration
    min_correspondence_distance: 0.02   # m, the bound shrinks towards this
    max_normal_angle_deg: 45.0          # correspondences whose normals differ more are rejected
    translation_tolerance: 5.0e-4       # m
    rotation_tolerance_rad: 5.0e-4
    depth_noise_weighting: true         # weight points by the inverse variance of Kinect depth noise
    robust_kernel_scale: 0.02           # m; 0 = no robust kernel
    coarse_levels: []                   # m; voxel sizes solved before the input resolution, coarsest first
    degeneracy_threshold: 0.01
    min_inliers: 30
    target_plane_radius: 0.03           # m; the keyframe's planes are refitted over it; 0 = keep its normals
    max_source_points: 6000             # source points used at the input resolution; 0 = all
    photometric_weight: 0.0             # colored ICP's intensity term against the geometric one; 0 = off
  fbr:
    mutual_check: true
    ratio_test: 0.9
    ransac_iterations: 10000
    confidence: 0.999
    inlier_distance: 0.0                # m; 0 = 2.5 x voxel_size
    edge_length_similarity: 0.9
    min_inliers: 10
    refine_iterations: 10               # keypoint-to-keypoint ICP rounds after RANSAC; 0 = off
    hypotheses: 4                       # distinct RANSAC answers checked (a rival reveals a repeated scene)
  verification:                         # what "converged" means: checked against both clouds
    enabled: true
    overlap_distance: 0.03              # m
    min_overlap: 0.5                    # of the source points the target's camera could see
    free_space_margin: 0.05             # m (at least 4 sigma of the depth noise)
    max_free_space: 0.15                # share of points where the other camera saw empty space
    min_visible_points: 100            # of the 1500 source points checked
    ambiguity_ratio: 0.7                # a pose 10 deg / 20 cm away scoring this share is a rival

map_accumulator:
  voxel_size: *voxel_size   # m; map voxel edge (may be coarser than the chain's)
  map_frame: map
  publish_rate: 1.0         # Hz; the map is published only while subscribed and changed
  min_hits: 2               # keyframes that must see a voxel before the map shows it (1 = all)
  prune_after_keyframes: 5  # an unconfirmed voxel goes once this many newer keyframes missed it; 0 = never
  revisit_radius: 0.3       # m; a keyframe this close to an older map keyframe's camera ...
  revisit_max_angle_deg: 20.0  # ... and within this angle of its optical axis ...
  revisit_min_overlap: 0.9  # ... with this share of its points near the map is a revisit: pose graph only (> 1 = off)
  revisit_cell: 0.03        # m; "near the map": a confirmed voxel in this cell or the 26 around it
  rebuild_tolerance: 0.01   # m; a loop closure rebuilds the map once it has moved a keyframe by more (map_bag's final map: by half a voxel)
  loop_closure:             # keyframe pose graph: loops verified by FBR + ICP, then optimized
    enabled: true
    voxel_size: *voxel_size # m; the chain's downsampling resolution, which loops are verified at
    num_threads: 2
    candidate_radius: 1.0   # m; older keyframes whose camera is this close are candidates (covers the drift)
    candidate_max_angle_deg: 45.0   # ... and whose optical axis is within this angle
    min_keyframe_separation: 10     # ... and that lie at least this many keyframes back
    max_candidates: 2       # nearest candidates verified per new keyframe (each costs FBR + ICP)
    revisit_loop_interval: 1   # a revisit is verified only this many keyframes after the last loop closed (more: less CPU, less accuracy)
    min_fbr_inliers: 20     # FBR RANSAC inliers a loop needs
    min_fitness: 0.4        # ICP fitness (fraction of points with a correspondence) a loop needs
    min_inliers: 1000       # ICP inliers a loop needs
    max_rms: 0.015          # m; ICP inlier RMS a loop may have at most
    max_correction: 0.5     # m; a loop moving the keyframes' relative pose more is a wrong match
    max_correction_deg: 20.0
    odometry_translation_sigma: 0.01   # m; per keyframe-to-keyframe odometry edge
    odometry_rotation_sigma_deg: 0.5
    loop_translation_sigma: 0.01       # m; per loop edge
    loop_rotation_sigma_deg: 0.5
    lost_translation_sigma: 1.0        # m; the odometry edge across a loss of tracking (the motion then is unknown)
    lost_rotation_sigma_deg: 45.0
    max_relocalization_keyframes: 15   # after a loss, keyframes stay out of the map until one closes a loop, at most this many
    relocalization_radius: 3.0         # m; while relocalizing, candidates this far and corrections this large
    relocalization_max_angle_deg: 90.0 # ... and turned this far
    relocalization_max_candidates: 4   # ... and this many verified per keyframe
    max_iterations: 30      # Levenberg-Marquardt iterations per optimization
