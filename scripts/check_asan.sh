#!/usr/bin/env bash
# `make check-asan`: builds the package with AddressSanitizer and UndefinedBehaviorSanitizer
# (-DKINECT_MAPPING_SANITIZE=ON, -O1) in build/asan and runs every core gtest under them, then
# builds the nodelets and runs one nodelet rostest (test_chain: the five nodelets in one manager).
# Any sanitizer report, failed test or failed build fails the run; the reports are in
# build/asan/sanitizer_logs/ and printed at the end.
#
# The nodelet manager is /usr/lib/nodelet/nodelet, not built with ASan: for it to load the
# sanitized nodelet library the ASan runtime must be the first library of the process, so the
# manager alone runs with LD_PRELOAD=libasan (a launch-prefix). Nothing else gets it: roslaunch,
# rostest and rosout are Python, and CPython under a preloaded ASan runtime reports its own
# allocations and leaks, or dies in the runtime's interceptors. Our own executables (gtests, the
# rostest's test program, camera_frames) are linked with the runtime and need no preload.
#
# KM_ASAN_DIR overrides the build folder; JOBS the make parallelism (default 2). A first build
# takes long (about an hour with JOBS=1 on a loaded 2-core machine): the instrumented PCL templates.
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
asan_dir="${KM_ASAN_DIR:-$KM_ROOT/build/asan}"
logs="$asan_dir/sanitizer_logs"

# The same layout as scripts/build.sh: a workspace whose package is a folder of links to the
# checkout's entries, so no search through the package meets the build folder again.
package_links="$asan_dir/ws/src/kinect_mapping"
mkdir -p "$package_links" "$asan_dir/ws/build"
find "$package_links" -mindepth 1 -maxdepth 1 -type l -delete
for entry in "$KM_ROOT"/*; do
  name="$(basename "$entry")"
  case "$name" in build | output) continue ;; esac
  ln -sfn "$entry" "$package_links/$name"
done
ln -sfn /usr/share/catkin/cmake/toplevel.cmake "$asan_dir/ws/src/CMakeLists.txt"
[ -d "$KM_ROOT/build" ] && touch "$KM_ROOT/build/CATKIN_IGNORE"

cd "$asan_dir/ws/build"
if [ ! -f Makefile ] || [ "$KM_ROOT/CMakeLists.txt" -nt Makefile ] || [ "$KM_ROOT/scripts/check_asan.sh" -nt Makefile ]; then
  # Open3D (benchmarks only) is left out: it is not built with the sanitizers and not under test.
  # -O1 -g1 instead of the release -O3 -g: the instrumented PCL templates compile about three
  # times faster, the tests still run at a usable speed, and line tables are all the reports need.
  cmake "$asan_dir/ws/src" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKINECT_MAPPING_SANITIZE=ON \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
    -DKINECT_MAPPING_WITH_OPEN3D=OFF -DCATKIN_DEVEL_PREFIX="$asan_dir/ws/devel" -DCATKIN_ENABLE_TESTING=ON \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
fi
make cmake_check_build_system >/dev/null
gtests=()
for source in "$KM_ROOT"/test/core/test_*.cpp; do gtests+=("$(basename "$source" .cpp)"); done
rm -rf "$logs" "$asan_dir/test_results" "$asan_dir/ros_log"
mkdir -p "$logs" "$asan_dir/test_results"
failed=()
# The gtests are built and run before the nodelets are built: their results stand even when the
# longer second half does not build. A failed build is a failure, reported at the end.
if ! make -k -j"${JOBS:-2}" "${gtests[@]}"; then
  failed+=(build:gtests)
fi

set +u
# shellcheck disable=SC1091
source "$asan_dir/ws/devel/setup.bash"
set -u
supp="$KM_ROOT/scripts/sanitizers"
# halt_on_error: the first report ends the process, so a test cannot pass over it.
export ASAN_OPTIONS="log_path=$logs/asan:halt_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="log_path=$logs/ubsan:halt_on_error=1:print_stacktrace=1:suppressions=$supp/ubsan.supp"
export OMP_WAIT_POLICY=passive
# GCC links UBSan as its own runtime beside ASan's, and with ASan in the process UBSan ignores
# log_path: its reports go to stderr. They are taken from each program's output into
# ubsan.NAME files, so that they count as reports like ASan's.
collect_ubsan_reports() {
  local name="$1"
  shift
  if grep -q ': runtime error: ' "$@" 2>/dev/null; then
    grep -h -A40 ': runtime error: ' "$@" >"$logs/ubsan.$name" || true
  fi
}

for test in "${gtests[@]}"; do
  binary="$asan_dir/ws/devel/lib/kinect_mapping/$test"
  echo "== $test"
  if [ ! -x "$binary" ]; then
    failed+=("$test")
    echo "not built"
    continue
  fi
  if ! "$binary" --gtest_output="xml:$asan_dir/test_results/$test.xml" >"$logs/$test.out" 2>&1; then
    failed+=("$test")
    tail -20 "$logs/$test.out"
  fi
  collect_ubsan_reports "$test" "$logs/$test.out"
  grep -E '^\[  (PASSED|FAILED) ' "$logs/$test.out" || true
done

# The rostest, its manager with the runtime preloaded (see the top). Leak checking is off in the
# manager: pluginlib's class_loader keeps the plugin libraries' objects for the process's life by
# design, and the manager is ended by a signal.
libasan="$(gcc -print-file-name=libasan.so)"
chain_test="$asan_dir/test_chain_asan.test"
cat >"$chain_test" <<XML
<launch>
  <node pkg="nodelet" type="nodelet" name="manager" args="manager" output="screen"
        launch-prefix="env LD_PRELOAD=$libasan ASAN_OPTIONS=$ASAN_OPTIONS:detect_leaks=0"/>
  <include file="\$(find kinect_mapping)/launch/includes/pipeline.launch.xml">
    <arg name="manager" value="manager"/>
    <arg name="depth_image" value="camera/depth/image_raw"/>
    <arg name="depth_camera_info" value="camera/depth/camera_info"/>
  </include>
  <test test-name="chain" pkg="kinect_mapping" type="test_chain" time-limit="900"/>
</launch>
XML
echo "== test_chain (rostest, nodelets under ASan)"
# test_chain/fast: the rostest's program without every tool its target depends on; it needs only
# the nodelets and camera_frames.
if ! make -j"${JOBS:-2}" kinect_mapping_nodelets camera_frames test_chain/fast; then
  failed+=(build:test_chain)
# rostest takes the package from the test file's folder unless told: this file is in none.
# The manager's output is in test_chain.out (output="screen"), the test program's under ROS_LOG_DIR.
elif ! ROS_LOG_DIR="$asan_dir/ros_log" rostest --package=kinect_mapping --pkgdir="$package_links" \
  --results-base-dir="$asan_dir/test_results" "$chain_test" >"$logs/test_chain.out" 2>&1; then
  failed+=(test_chain)
  tail -30 "$logs/test_chain.out"
fi
mapfile -t node_logs < <(find "$asan_dir/ros_log" -name '*.log' 2>/dev/null)
collect_ubsan_reports test_chain "$logs/test_chain.out" "${node_logs[@]}"
grep -E '^SUMMARY|^ \* RESULT|^ \* TESTS' "$logs/test_chain.out" || true

reports=("$logs"/asan.* "$logs"/ubsan.*)
found=0
for report in "${reports[@]}"; do
  [ -e "$report" ] || continue
  found=$((found + 1))
  echo "---- $report"
  head -60 "$report"
done
echo
echo "check-asan: ${#gtests[@]} gtest programs and test_chain; ${#failed[@]} failed${failed[*]:+: ${failed[*]}}; $found sanitizer report(s) in $logs"
[ ${#failed[@]} -eq 0 ] && [ "$found" -eq 0 ]
