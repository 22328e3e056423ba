#!/usr/bin/env bash
# Throughput of map_bag on a simulated bag: renders 10 s of the scripted loop at 30 Hz into
# build/bench/ (once; reused while simulate_bag is unchanged), maps it with ICP and prints fps and
# ms/frame, overall and per stage, from summary.json. Not a test: the issue's target is >= 30 fps
# on a 2-core machine, and the numbers depend on what else the machine is doing.
# Usage: scripts/bench_map_bag.sh [extra map_bag flags, e.g. --config FILE.yaml]
#   KM_WORKSPACE=DIR  use the build in DIR (with DIR/devel) instead of build/ws
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
KM_WS="${KM_WORKSPACE:-$KM_WS}"
km_source_workspace

bench="$KM_ROOT/build/bench"
mkdir -p "$bench"
touch "$KM_ROOT/build/CATKIN_IGNORE"
simulate_bag="$(catkin_find --first-only --libexec kinect_mapping simulate_bag)"
map_bag="$(catkin_find --first-only --libexec kinect_mapping map_bag)"
bag="$bench/sim_10s.bag"
if [ ! -f "$bag" ] || [ "$simulate_bag" -nt "$bag" ]; then
  "$simulate_bag" --output "$bag" --duration 10 --rate 30 --groundtruth "$bench/sim_10s_groundtruth.txt"
fi

rm -rf "$bench/out"
"$map_bag" --bag "$bag" --output "$bench/out" --method icp "$@"

# The system interpreter: only the standard library is needed, and pyenv's may be first on PATH.
/usr/bin/python3 - "$bench/out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"frames {s['frames']}, tracked {s['tracked']}, failures {s['failures']}, method {s['method']}")
print(f"fps {s['fps']:.1f} (wall clock, bag reading included; target >= 30)")
print(f"ms/frame mean {s['ms_per_frame_mean']:.1f}, median {s['ms_per_frame_median']:.1f}, "
      f"max {s['ms_per_frame_max']:.1f}")
print("stage medians (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in s["stage_ms_median"].items()))
print(f"map {s['map_points']} points, {s['map_bytes'] / 1e6:.1f} MB")
PY
evaluate="$(catkin_find --first-only --libexec kinect_mapping evaluate_trajectory || true)"
if [ -n "$evaluate" ]; then
  "$evaluate" "$bench/sim_10s_groundtruth.txt" "$bench/out/trajectory.txt" | grep -E '^(poses|ate_rmse|ate_max)' || true
fi
