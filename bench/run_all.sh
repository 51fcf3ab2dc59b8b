#!/usr/bin/env bash
# Every benchmark (bench/run_all.py) in the project's venv; the JSON summary goes to bench/results/.
#   bench/run_all.sh [--quick] [--out FILE]
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
py=$("$repo/scripts/setup_env.sh" --test | tail -n 1)
cd "$repo"
exec "$py" -m bench.run_all "$@"
