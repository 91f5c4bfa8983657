# Source this file (bash) to use the workspace: the venv, the colcon install and the
# project's DDS defaults. Discovery stays on this machine unless you override it, e.g.
#   ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET source scripts/env.sh     # for a lab network
_RIG_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

if [[ -f /opt/ros/jazzy/setup.bash && "${RIG_USE_SYSTEM_ROS:-auto}" != "0" && -z "${ROS_DISTRO:-}" ]]; then
    set +u; source /opt/ros/jazzy/setup.bash; set -u 2>/dev/null || true
fi
if [[ -f "$_RIG_ROOT/.venv/bin/activate" ]]; then
    # shellcheck disable=SC1091
    source "$_RIG_ROOT/.venv/bin/activate"
    export AMENT_PREFIX_PATH="$_RIG_ROOT/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
if [[ -f "$_RIG_ROOT/install/setup.bash" ]]; then
    # colcon's setup scripts read unset variables; relax nounset while they run.
    _rig_had_u=0; [[ $- == *u* ]] && _rig_had_u=1; set +u
    # shellcheck disable=SC1091
    source "$_RIG_ROOT/install/setup.bash"
    ((_rig_had_u)) && set -u
    unset _rig_had_u
fi

export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PYTHONUNBUFFERED=1
export RIG_ROOT="$_RIG_ROOT"
# The `rig` command line (a console script of rig_tools) on PATH.
if [[ -d "$_RIG_ROOT/install/rig_tools/lib/rig_tools" && ":$PATH:" != *":$_RIG_ROOT/install/rig_tools/lib/rig_tools:"* ]]; then
    export PATH="$_RIG_ROOT/install/rig_tools/lib/rig_tools:$PATH"
fi
unset _RIG_ROOT
