#!/usr/bin/env bash
# Set up (if needed) and run the main job: the closed-loop demo on the paper's task.
# Extra arguments go to xr-demo (e.g. --json, --wall-time, --goal 1.2 1.8 30).
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
bash scripts/setup.sh
exec .venv/bin/xr-demo "$@"
