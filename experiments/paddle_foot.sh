#!/usr/bin/env bash
# The ICEM paddle-foot experiment (paper section III, Figs. 6-8) as a graph of ROS 2 node processes.
#
#   experiments/paddle_foot.sh [--icem true|false|both]
#                              [--terrain flat|height_error|slope_lateral|slope_longitudinal|bump|random]
#                              [--steps N] [--seed S] [--out DIR] [--storage mcap|sqlite3] [--offline]
#                              [--processes per-node|per-side|one] [--nice N] [--executor events|single]
#                              [--timing lockstep|free_running] [--real-time-factor R]
#                              [--allow-faults] [--start-timeout SEC] [--max-stale-share F]
#                              [--config FILE] [--set [NODE.]GROUP.NAME=VALUE ...] [--timeout SEC]
#
# Sets up the venv (.venv) on first use, then runs hadamard_contact_ros.experiment.paddle_foot: each node
# (icem_controller, paddle_foot_plant, bag_recorder) its own process in a ROS domain of its own (localhost
# discovery), a rosbag2 bag in DIR/bag, then DIR/metrics.json and DIR/figures/*.png (--icem both: DIR/baseline,
# DIR/icem and the comparison figures in DIR/figures). Exit 0 on success, 1 naming the node that failed,
# 2 on a bad parameter or usage (1 also for an invalid free-running run unless --allow-faults). --help lists
# every option.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
py=$("$repo/scripts/setup_env.sh" | tail -n 1)
cd "$repo"
exec "$py" -m hadamard_contact_ros.experiment.paddle_foot "$@"
