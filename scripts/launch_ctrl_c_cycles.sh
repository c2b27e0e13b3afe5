#!/usr/bin/env bash
# N cycles of `ros2 launch xr_planner_ros closed_loop.launch.py` + Ctrl-C pressed twice (SIGINT
# to the whole process group, 0.2 s apart), with the real ros2 CLI of ../shared/ros2cli and the
# package built by colcon into a scratch workspace. Prints one JSON line per cycle with the exit
# code of launch and of every node, then "K of N cycles exited cleanly"; exits 1 unless all did.
# Usage: bash scripts/launch_ctrl_c_cycles.sh [N=20] [--run-s S=5] [--launch-process-only]
# Uses ROS_DOMAIN_ID (or XR_TEST_ROS_DOMAIN_ID) if set; traffic stays on loopback.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
[ -x .venv/bin/python ] || bash scripts/setup.sh
exec .venv/bin/python test/ros2_cli_harness.py cycles "$@"
