#!/usr/bin/env bash
# Run a command in the workspace's ROS 2 environment: exactly what `source ros2_ws/install/setup.bash` gives a
# new shell (the venv underlay included), plus localhost-only DDS discovery unless the caller chose otherwise.
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SETUP="$ROOT/ros2_ws/install/setup.bash"
[[ -f "$SETUP" ]] || { echo "with_ros: $SETUP is missing: run 'make bootstrap' first" >&2; exit 1; }
[[ $# -gt 0 ]] || { echo "usage: scripts/with_ros.sh COMMAND [ARGS...]" >&2; exit 2; }
# shellcheck disable=SC1090
source "$SETUP"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec "$@"
