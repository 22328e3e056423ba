#!/usr/bin/env bash
# The main job on the embedded default: a simulated Kinect loop through the room, mapped with the
# same core the nodelets run, evaluated against its ground truth.
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
km_source_workspace

out="$KM_ROOT/output"
method="${METHOD:-icp}"
mkdir -p "$out"
echo "demo: rendering one loop of the simulated Kinect into $out/simulated.bag"
rosrun kinect_mapping simulate_bag --output "$out/simulated.bag" --groundtruth "$out/groundtruth.txt"
echo "demo: mapping it with $method"
rosrun kinect_mapping map_bag --bag "$out/simulated.bag" --output "$out" --method "$method"
echo "demo: trajectory against ground truth"
rosrun kinect_mapping evaluate_trajectory "$out/groundtruth.txt" "$out/trajectory.txt" --plot "$out/trajectory.png"
rosrun kinect_mapping render_map --map "$out/map.pcd" --output "$out/map.png"
cat <<EOT

demo: done. Written to $out/:
  map.pcd          the map (view: pcl_viewer $out/map.pcd)
  map.png          a top view of the map
  trajectory.txt   the estimated camera trajectory (TUM format)
  groundtruth.txt  the simulated camera's true trajectory (TUM format)
  trajectory.png   estimate against ground truth, seen from above
  stats.csv, summary.json  per-frame statistics and the run's summary
EOT
