#!/usr/bin/env bash
# Create (or refresh) the project's venv at $HCR_VENV (default: <repo>/.venv) and install the package.
#   scripts/setup_env.sh [--test]      --test also installs the test requirements
# Where a sourced ROS 2 Jazzy is present (ROS_DISTRO=jazzy and its rclpy importable), the venv is made with
# --system-site-packages and uses that install instead of the PyPI wheels.
# Prints the venv's python path on the last line. Idempotent: a venv whose requirements are unchanged is kept.
# Progress (a line per step, pip's own progress bar) goes to stderr when it is a terminal, or with
# HCR_PROGRESS=1.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=${HCR_VENV:-$repo/.venv}
want_test=0
case "${1:-}" in
  --test) want_test=1 ;;
  "") ;;
  -h|--help)
    sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'
    exit 0 ;;
  *) echo "setup_env: unknown option '$1' (use --test or --help)" >&2; exit 2 ;;
esac
progress=0
{ [ -t 2 ] || [ "${HCR_PROGRESS:-0}" = 1 ]; } && progress=1
step() { [ $progress = 1 ] && echo "setup_env: $*" >&2; return 0; }

pick_python() {
  for p in ${HCR_PYTHON:-} python3.11 python3.12 python3.13 python3.10 python3; do
    if command -v "$p" >/dev/null 2>&1 &&
       "$p" -c 'import sys; sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 13) else 1)' 2>/dev/null; then
      echo "$p"; return 0
    fi
  done
  echo "setup_env: need CPython 3.10-3.13 (found none); install python3 and python3-venv" >&2
  return 1
}

system_ros=0
if [ "${ROS_DISTRO:-}" = "jazzy" ] && python3 -c 'import rclpy' >/dev/null 2>&1; then
  system_ros=1
fi

stamp_file=$venv/.hcr-requirements
want_stamp=$( (cat "$repo/requirements.txt"; [ $want_test = 1 ] && cat "$repo/requirements-test.txt"; \
               echo "system_ros=$system_ros"; cat "$repo/setup.py") | sha256sum | cut -c1-16)
if [ -x "$venv/bin/python" ] && [ -f "$stamp_file" ] && grep -q "$want_stamp" "$stamp_file"; then
  echo "$venv/bin/python"; exit 0
fi
# A test venv also satisfies the plain request.
if [ $want_test = 0 ] && [ -x "$venv/bin/python" ] && [ -f "$stamp_file" ] && grep -q 'test' "$stamp_file"; then
  echo "$venv/bin/python"; exit 0
fi

if [ ! -x "$venv/bin/python" ]; then
  step "creating the venv $venv"
  if [ $system_ros = 1 ]; then
    python3 -m venv --system-site-packages "$venv" >&2
  else
    py=$(pick_python)
    "$py" -m venv "$venv" >&2 || { echo "setup_env: '$py -m venv' failed; install the python3-venv package" >&2; exit 1; }
  fi
fi
pip=("$venv/bin/python" -m pip install --disable-pip-version-check)
[ $progress = 1 ] || pip+=(-q)
reqs=("-r" "$repo/requirements.txt")
if [ $system_ros = 1 ]; then
  grep -v '^ros-jazzy' "$repo/requirements.txt" > "$venv/.req-nonros.txt"
  reqs=("-r" "$venv/.req-nonros.txt")
fi
[ $want_test = 1 ] && reqs+=("-r" "$repo/requirements-test.txt")
echo "setup_env: installing into $venv ..." >&2
step "1/3 dependencies: ${reqs[*]}"
# (grep drops the "Location ... is ignored" noise some pip configurations print for every package)
# (grep exits 1 when it passes no line, e.g. when pip printed only that noise: not a failure of pip's)
quiet() { "$@" 2>&1 | { grep -v "^WARNING: Location '" >&2 || true; }; return "${PIPESTATUS[0]}"; }
quiet "${pip[@]}" "${reqs[@]}"
step "2/3 the package (editable)"
quiet "${pip[@]}" --no-deps -e "$repo"
step "3/3 checking the imports"
"$venv/bin/python" -c 'import rclpy, rosbags, numpy, scipy, matplotlib' >&2
echo "$want_stamp $([ $want_test = 1 ] && echo test)" > "$stamp_file"
step "done"
echo "$venv/bin/python"
