# Parameters for hand-held RGB-D data with large steps between frames: a camera carried around a
# room and recorded (or kept) at a few frames per second, where consecutive frames are decimetres
# and tens of degrees apart. The defaults (config/mapping.yaml) are tuned for a Kinect at 30 Hz and
# lose track on such data; everything not set here keeps its default. Use it with
#   map_bag --bag IN.bag --output DIR --config $(rospack find kinect_mapping)/config/handheld.yaml
#   roslaunch kinect_mapping replay.launch bag:=IN.bag method:=fbr_icp \
#       config:=$(rospack find kinect_mapping)/config/handheld.yaml
# (the launch files set odometry/method from their method arg: pass method:=fbr_icp there).
# Each frame takes longer than with the defaults (feature matching with dense keypoints and a long
# RANSAC): offline or at a low rate, not for a live 30 Hz camera.
#
# Why each setting (measured on slambook2's ch5 frames: five frames 0.23-0.73 m and up to 25 deg
# apart, of which the defaults track 2):
# - fbr_icp: ICP from the previous pose does not reach the next frame (not even from coarse levels
#   of 0.32 m down); feature-based registration (FBR) gives it the starting guess.
# - FBR finds only 20-70 consistent matches among a few hundred when frames overlap little, so it
#   needs dense keypoints (every 3 cm instead of 5 voxels), no ratio test, and a RANSAC bound that
#   does not stop early: with the default 10000 iterations / 0.999 it fails on some frame for most
#   descriptor radii.
# - ICP refits the keyframe's planes over 2 voxels: over 1 voxel (0.02 m) only 4-9 % of a frame falls
#   within its inlier distance after a large step, below any sensible min_fitness.
# - max_translation 1.0 m: steps of up to 0.73 m are real motion here, not a registration failure;
#   min_fitness 0.1: a 25 deg step leaves only 23 % of the frame within ICP's inlier distance of the
#   keyframe.
# - min_hits 1: frames that barely overlap see most voxels once; such a voxel is no noise.
# On ch5, relative to frame 1: 2.3-4.3 cm, 0.9-1.0 deg off the reference poses (FBR alone 5-14 cm,
# 1-4 deg); voxels of 1.5-2.5 cm, descriptors of 0.25-0.4 m and keypoints every 2-4 cm give about the
# same (2.2-4.5 cm, 0.6-1.2 deg). With the ratio test at 0.9 the first step fails for descriptors of
# 0.35 m and more.
downsample:
  voxel_size: &voxel_size 0.02
features:
  voxel_size: *voxel_size
  keypoint_radius: 0.03
  descriptor_radius: 0.3
odometry:
  method: fbr_icp
  voxel_size: *voxel_size
  max_translation: 1.0
  min_fitness: 0.1
  icp:
    target_plane_radius: 0.04
  fbr:
    ratio_test: 1.0
    ransac_iterations: 100000
    confidence: 0.99999
map_accumulator:
  min_hits: 1
