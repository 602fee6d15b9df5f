#!/usr/bin/env bash
# The test command: build the environment if needed, then run the whole suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/setup_env.sh")"
cd "$root"
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
