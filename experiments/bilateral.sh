#!/usr/bin/env bash
# The bilateral teleoperation experiment (paper section II, Figs. 2-3) as a graph of ROS 2 node processes.
#
#   experiments/bilateral.sh [--controller modal|position_symmetric|position_symmetric_dob[,...]]
#                            [--out DIR] [--duration SEC] [--storage mcap|sqlite3] [--offline]
#                            [--processes per-node|per-side|one] [--nice N] [--executor events|single]
#                            [--timing lockstep|free_running] [--allow-faults] [--start-timeout SEC]
#                            [--max-stale-share F]
#                            [--real-time-factor R] [--set NODE.PARAM=VALUE ...] [--timeout SEC]
#                            [--side master|slave --domain-id N [--discovery subnet|localhost]]
#
# Sets up the venv (.venv) on first use, then runs hadamard_contact_ros.experiment.bilateral: every node
# its own process in a ROS domain of its own (localhost discovery), a rosbag2 bag in DIR/bag, then
# DIR/metrics.json and DIR/figures/*.png. Exit 0 on success, 1 naming the node that failed, 2 on a bad
# parameter. --help lists every option. --side runs one side of a run whose other side is on another host
# (docs/two_hosts.md).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
py=$("$repo/scripts/setup_env.sh" | tail -n 1)
cd "$repo"
exec "$py" -m hadamard_contact_ros.experiment.bilateral "$@"
