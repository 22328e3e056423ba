#!/usr/bin/env bash
# Builds the package in a catkin workspace under build/ws (git-ignored).
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"

mkdir -p "$KM_WS/src"
# The workspace's src holds a link back to the repository; catkin stops crawling at the first
# package.xml, and the markers keep any crawl that starts above the repository out of build/.
ln -sfn ../../.. "$KM_WS/src/kinect_mapping"
touch "$KM_ROOT/build/CATKIN_IGNORE" "$KM_ROOT/build/rospack_nosubdirs"

cd "$KM_WS"
catkin_make -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-RelWithDebInfo}" \
  -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
  -DCATKIN_ENABLE_TESTING=ON -j"${JOBS:-2}" "$@"
