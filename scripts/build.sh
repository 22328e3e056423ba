#!/usr/bin/env bash
# Builds the package in a catkin workspace under build/ (git-ignored).
#
# The workspace is build/.ws, reached as build/ws. Its src/kinect_mapping is a folder of links to
# the repository's top-level entries, all but build/ and output/: rospack, rosrun and roslaunch
# see the package without the workspace inside it, so no walk through the package's folders
# (rosrun's `find -L`, roslaunch's and rostest's searches) meets the workspace again and loops.
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"

real_ws="$KM_ROOT/build/.ws"
if [ -d "$KM_ROOT/build/ws" ] && [ ! -L "$KM_ROOT/build/ws" ]; then
  echo "build: replacing the old workspace layout in build/ws"
  rm -rf "$KM_ROOT/build/ws"
fi
mkdir -p "$real_ws/src" "$real_ws/build"
package_links="$real_ws/src/kinect_mapping"
# The old layout linked the whole repository here.
[ -L "$package_links" ] && rm "$package_links"
mkdir -p "$package_links"
find "$package_links" -mindepth 1 -maxdepth 1 -type l -delete
for entry in "$KM_ROOT"/*; do
  name="$(basename "$entry")"
  case "$name" in build | output) continue ;; esac
  ln -sfn "$entry" "$package_links/$name"
done
ln -sfn .ws "$KM_ROOT/build/ws"
# Keeps catkin from crawling into build/ when the repository sits in someone's workspace.
touch "$KM_ROOT/build/CATKIN_IGNORE"
# catkin caches the test environment at configure time with only the devel folders that exist
# then: without this one the rostests' Python tools (rostopic, rosservice) miss our messages.
mkdir -p "$real_ws/devel/lib/python3/dist-packages"
cd "$real_ws/build"
if [ ! -f Makefile ] || [ "$KM_ROOT/CMakeLists.txt" -nt Makefile ]; then
  cmake "$real_ws/src/kinect_mapping" -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-RelWithDebInfo}" \
    -DCATKIN_DEVEL_PREFIX="$real_ws/devel" -DCATKIN_ENABLE_TESTING=ON \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
fi
# Picks up source files added since the last configure (the globs are CONFIGURE_DEPENDS).
make cmake_check_build_system >/dev/null
make -j"${JOBS:-2}" "$@"
