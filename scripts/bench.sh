#!/usr/bin/env bash
# `make bench`: the benchmarks that print numbers beside their peers. Not tests: the numbers depend
# on what else the machine is doing.
set -euo pipefail
here="$(dirname "$0")"
# The bench_* tools are not part of the default build.
"$here/build.sh" benchmarks
echo "bench: map_bag throughput on 10 s of the simulated loop"
"$here/bench_map_bag.sh"
echo "bench: registration against PCL and Open3D (writes build/bench/registration.md)"
mkdir -p "$here/../build/bench"
"$here/bench_registration.sh" --out "$here/../build/bench/registration.md" >/dev/null
echo "bench: wrote build/bench/registration.md"
echo "bench: accuracy on the simulated paths and the real triples (writes build/bench/accuracy.md)"
(
  source "$here/ros_env.sh"
  km_source_workspace
  # Idle OpenMP threads would otherwise spin and steal the core the other thread needs.
  OMP_WAIT_POLICY=passive "$(catkin_find --first-only --libexec kinect_mapping bench_accuracy)" \
    --data "$KM_ROOT/../shared/data" --out "$KM_ROOT/build/bench/accuracy.md" >/dev/null
)
echo "bench: wrote build/bench/accuracy.md"
