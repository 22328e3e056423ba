#!/usr/bin/env bash
# Installs the Debian packages kinect_mapping needs, only those that are missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  ros-base-dev catkin python3-catkin-pkg python3-rospkg python3-rosdep2
  libroscpp-dev libnodelet-dev libnodeletlib-dev libnodeletlib-tools pluginlib-dev
  libpcl-ros-dev libpcl-conversions-dev libpcl-dev libeigen3-dev libnanoflann-dev
  libceres-dev
  libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev libstd-msgs-dev libstd-srvs-dev
  libtf2-dev libtf2-ros-dev libtf2-eigen-dev libtf2-geometry-msgs-dev libtf2-msgs-dev
  librosbag-dev libmessage-filters-dev ros-message-generation ros-message-runtime
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  libdiagnostic-msgs-dev libdiagnostic-updater-dev libopenni2-dev libfreenect-dev libopencv-dev libcv-bridge-dev libimage-transport-dev libyaml-cpp-dev libopen3d-dev libgtest-dev googletest
  python3-rostest python3-rosbag python3-roslaunch python3-rostopic rosbash topic-tools
  # What the README's commands need against the running chain: the Python message and service
  # classes (rostopic, rosservice), the service, param and node tools, tf_echo and tf2's echo.
  python3-rosservice python3-rosparam python3-rosnode python3-std-srvs python3-std-msgs
  python3-sensor-msgs python3-geometry-msgs python3-nav-msgs python3-tf2-msgs python3-tf2-ros
  python3-diagnostic-msgs tf-tools tf2-tools
  rviz xvfb xauth imagemagick
  python3-matplotlib
)

if [ -f /etc/os-release ] && grep -q '^ID=ubuntu' /etc/os-release; then
  echo "install_deps: Ubuntu detected. With ROS Noetic from packages.ros.org, install the"
  echo "dependencies with rosdep instead:  rosdep install --from-paths . --ignore-src -y"
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "install_deps: no apt-get here; install the packages listed in $0 by hand." >&2
  exit 0
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} Debian packages are installed."
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
$sudo apt-get update -q
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
