# Sourced by the other scripts: where the build lives, and a ROS-capable Python.
# The pyenv python3 that may come first on PATH has no ROS modules; catkin, roslaunch and rostest
# must run with the system interpreter.
KM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
KM_WS="$KM_ROOT/build/ws"
export PATH="/usr/bin:/bin:$PATH"
export PYTHONNOUSERSITE=1
unset PYTHONPATH PYENV_VERSION
km_source_workspace() {
  # setup.bash reads unset variables, so it cannot run under `set -u`.
  set +u
  # shellcheck disable=SC1091
  source "$KM_WS/devel/setup.bash"
  set -u
}
