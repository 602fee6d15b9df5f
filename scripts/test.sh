#!/usr/bin/env bash
# The test command: build the environment if needed, lint and format-check (ruff, ruff.toml),
# then run the whole suite. The fast subset (no ROS, nothing compiled):
#   bash scripts/test.sh -m "not ros and not slow and not compiled"
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/setup_env.sh")"
cd "$root"
"$venv/bin/ruff" check .
"$venv/bin/ruff" format --check .
# Two workers by default (QUADFTC_TEST_WORKERS=0 runs in this process). Tests that share a compile,
# a build or a module fixture go to one worker together (test/conftest.py); each worker leases its
# own ROS domain.
workers="${QUADFTC_TEST_WORKERS:-2}"
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider -n "$workers" --dist loadgroup "$@"
