#!/usr/bin/env bash
# Runs the registration benchmark (our ICP against PCL's and Open3D's on the same pairs, then the
# per-stage timing of the odometry path) on a built workspace; builds nothing. Not a test: the
# numbers depend on what else the machine is doing. Takes about five minutes on two cores.
# Usage: scripts/bench_registration.sh [--out FILE.md] [other bench_registration flags]
#   KM_WORKSPACE=DIR  use the build in DIR (with DIR/devel) instead of build/ws
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
KM_WS="${KM_WORKSPACE:-$KM_WS}"
km_source_workspace

bench="$(catkin_find --first-only --libexec kinect_mapping bench_registration)"
# Idle OpenMP threads would otherwise spin and steal the core the other thread needs.
export OMP_WAIT_POLICY=passive
"$bench" --data "$KM_ROOT/../shared/data" "$@"
