# Source me: a shell with ROS 2 Jazzy + the ToeTune venv + the built workspace.
#   source scripts/env.sh               (after scripts/setup.sh)
#   source scripts/env.sh --no-workspace (ROS + venv only; used by setup.sh)
# ROS setup files are not nounset-safe: relax -u while sourcing, restore it after.
case $- in *u*) _tt_nounset=1; set +u ;; *) _tt_nounset=0 ;; esac
_tt_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_tt_ros="${TOETUNE_ROS_DIR:-/opt/ros/jazzy}"

if [ -f "$_tt_ros/setup.bash" ]; then
  # shellcheck source=/dev/null
  source "$_tt_ros/setup.bash"
fi
# shellcheck source=/dev/null
source "$_tt_root/.venv/bin/activate"
if [ ! -f "$_tt_ros/setup.bash" ]; then
  # ROS from PyPI wheels: the venv prefix is the underlay.
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  export ROS_DISTRO=jazzy
  export ROS_VERSION=2
  export ROS_PYTHON_VERSION=3
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export TOETUNE_ROOT="$_tt_root"

if [ "${1:-}" != "--no-workspace" ] && [ -f "$_tt_root/ros_ws/install/setup.bash" ]; then
  # shellcheck source=/dev/null
  source "$_tt_root/ros_ws/install/setup.bash"
fi
[ "$_tt_nounset" = 1 ] && set -u
unset _tt_root _tt_ros _tt_nounset
