#!/usr/bin/env bash
# Builds the package under build/ws (git-ignored): the repository root is the catkin package and is
# configured directly, without a src/ link back into the checkout, so nothing that walks the
# package's folders (rospack, roslaunch's find) can loop through build/.
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"

mkdir -p "$KM_WS/build"
# Keeps catkin from crawling into build/ when the repository sits in someone's workspace.
touch "$KM_ROOT/build/CATKIN_IGNORE"
cd "$KM_WS/build"
if [ ! -f Makefile ] || [ "$KM_ROOT/CMakeLists.txt" -nt Makefile ]; then
  cmake "$KM_ROOT" -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-RelWithDebInfo}" \
    -DCATKIN_DEVEL_PREFIX="$KM_WS/devel" -DCATKIN_ENABLE_TESTING=ON \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
fi
# Picks up source files added since the last configure (the globs are CONFIGURE_DEPENDS).
make cmake_check_build_system >/dev/null
make -j"${JOBS:-2}" "$@"
