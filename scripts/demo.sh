#!/usr/bin/env bash
# The main job on the embedded default: a simulated Kinect loop through the room, mapped with the
# same core the nodelets run, evaluated against its ground truth.
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
km_source_workspace

out="$KM_ROOT/output"
method="${METHOD:-icp}"
# The simulated sensor: kinect (default), basic (the model of the earlier demo figures) or ideal.
noise_model="${NOISE_MODEL:-kinect}"
mkdir -p "$out"
echo "demo: rendering one loop of the simulated Kinect ($noise_model model) into $out/simulated.bag"
# Uncompressed, as rosbag record writes: lz4 saves a fifth of the bag's size on noisy depth and costs
# map_bag about a sixth of its speed in decompression.
rosrun kinect_mapping simulate_bag --output "$out/simulated.bag" --groundtruth "$out/groundtruth.txt" \
  --noise-model "$noise_model" --compression none
echo "demo: mapping it with $method"
rosrun kinect_mapping map_bag --bag "$out/simulated.bag" --output "$out" --method "$method"
echo "demo: trajectory against ground truth"
rosrun kinect_mapping evaluate_trajectory "$out/groundtruth.txt" "$out/trajectory.txt" --plot "$out/trajectory.png"
rosrun kinect_mapping render_map --map "$out/map.pcd" --output "$out/map.png"
echo "demo: the simulated Kinect beside a real one"
rosrun kinect_mapping sensor_model_report --output "$out/sensor_model" --data "$KM_ROOT/../shared/data" \
  --noise-model "$noise_model"
rosrun kinect_mapping plot_sensor_model "$out/sensor_model" --output "$out/sensor_model.png"
cat <<EOT

demo: done. Written to $out/:
  map.pcd          the map (view: pcl_viewer $out/map.pcd)
  map.png          a top view of the map
  trajectory.txt   the estimated camera trajectory (TUM format)
  groundtruth.txt  the simulated camera's true trajectory (TUM format)
  trajectory.png   estimate against ground truth, seen from above
  sensor_model.png a simulated depth frame beside a real Kinect's, plane residuals at 1-3 m
                   (its data in sensor_model/)
  stats.csv, summary.json  per-frame statistics and the run's summary
EOT
