#!/usr/bin/env bash
# Soak test, not in CI: runs the simulated camera through the full chain (launch/simulation.launch)
# for DURATION seconds (default 1800) and records the chain process's resident memory, CPU and the
# odometry's per-frame latency every SOAK_INTERVAL seconds (default 10) to soak.csv, plotted to
# soak.png. Fails (exit 1) when, after SOAK_WARMUP seconds (default 120: the room is mapped),
# memory grows faster than SOAK_MAX_RSS_SLOPE MB/min (default 1) or the mean latency faster than
# SOAK_MAX_LATENCY_SLOPE ms/min (default 1).
#
#   scripts/soak.sh [DURATION] [simulation.launch args...]      e.g. scripts/soak.sh 600 method:=fbr
#
# Output in SOAK_OUTPUT (default output/soak-DATE/): soak.csv, soak.png, roslaunch.log. It runs its
# own ROS master on a free port, so it does not disturb (or get disturbed by) another one.
# KM_DEVEL=.../devel uses that workspace instead of build/ws's (scripts/build.sh).
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
duration="${1:-1800}"
shift || true
interval="${SOAK_INTERVAL:-10}"
warmup="${SOAK_WARMUP:-120}"
output="${SOAK_OUTPUT:-$KM_ROOT/output/soak-$(date +%Y%m%d-%H%M%S)}"
if [ -n "${KM_DEVEL:-}" ]; then
  set +u
  # shellcheck disable=SC1091
  source "$KM_DEVEL/setup.bash"
  set -u
else
  km_source_workspace
fi
mkdir -p "$output"

port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])')"
export ROS_MASTER_URI="http://localhost:$port"
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
# By path: a second copy of the package on ROS_PACKAGE_PATH (a workspace linking the whole
# checkout) would make `roslaunch kinect_mapping simulation.launch` ambiguous.
roslaunch -p "$port" "$KM_ROOT/launch/simulation.launch" "$@" >"$output/roslaunch.log" 2>&1 &
launch_pid=$!
stop_launch() {
  if kill -0 "$launch_pid" 2>/dev/null; then
    kill -INT "$launch_pid"
    wait "$launch_pid" || true
  fi
}
trap stop_launch EXIT
trap 'exit 130' INT TERM
sleep 5
if ! kill -0 "$launch_pid" 2>/dev/null; then
  echo "soak: roslaunch failed:" >&2
  tail -5 "$output/roslaunch.log" >&2
  exit 1
fi

echo "soak: ${duration} s of simulation.launch $*, master on port $port, output in $output"
rosrun kinect_mapping soak_monitor --output "$output/soak.csv" --duration "$duration" --interval "$interval"
rosrun kinect_mapping plot_soak "$output/soak.csv" --output "$output/soak.png" --warmup "$warmup" \
  --max-rss-slope "${SOAK_MAX_RSS_SLOPE:-1}" --max-latency-slope "${SOAK_MAX_LATENCY_SLOPE:-1}"
