# Parameters for slambook2's ch5 RGB-D frames (test_tum_to_bag with map_bag, test_replay with
# replay.launch); everything not set here keeps its default. The five frames are 0.23-0.73 m and
# up to 25 deg apart, far beyond what the defaults (tuned for 30 Hz) bridge:
# - fbr_icp: ICP from the previous pose does not reach the next frame (not even from coarse
#   levels of 0.32 m down); FBR gives it the guess. Launch files set registration/method from
#   their method arg: pass method:=fbr_icp there.
# - FBR finds only 20-70 consistent matches among a few hundred, so it needs dense keypoints
#   (3 cm instead of 5 voxels), no ratio test, and a RANSAC bound that does not stop early: with
#   the default 10000 iterations / 0.999 it fails on some frame for most descriptor radii.
# - ICP refits the keyframe's planes over 2 voxels: over 1 voxel (0.02 m) only 4-9 % of the first
#   frames fall within its inlier distance, below any sensible min_fitness.
# - max_translation 1.0 m: the steps are up to 0.73 m; min_fitness 0.1: the first step (25 deg)
#   leaves 23 % of the frame within ICP's inlier distance of the keyframe.
# Measured with map_bag against pose.txt, relative to frame 1: 2.3-4.3 cm, 0.9-1.0 deg (FBR alone
# 5-14 cm, 1-4 deg); with voxels of 1.5-2.5 cm, descriptors of 0.25-0.4 m, keypoints every
# 2-4 cm: 2.2-4.5 cm, 0.6-1.2 deg. With the ratio test at 0.9 the first step fails for
# descriptors of 0.35 m and more.
downsample:
  leaf_size: 0.02
features:
  leaf_size: 0.02
  keypoint_radius: 0.03
  descriptor_radius: 0.3
registration:
  method: fbr_icp
  leaf_size: 0.02
  max_translation: 1.0
  min_fitness: 0.1
  icp:
    target_plane_radius: 0.04
  fbr:
    ratio_test: 1.0
    ransac_iterations: 100000
    confidence: 0.99999
map_accumulator:
  # Five frames that barely overlap: a voxel one frame saw is no noise, show it.
  min_hits: 1
