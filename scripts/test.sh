#!/usr/bin/env bash
# Set up the test venv (.venv, with the test requirements) and run the whole test suite.
#   scripts/test.sh [pytest args...]
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
py=$("$repo/scripts/setup_env.sh" --test | tail -n 1)
cd "$repo"
exec "$py" -m pytest "$@"
