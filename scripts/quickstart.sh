#!/usr/bin/env bash
# The main job: set everything up on a fresh machine and run one fault-tolerant control trial.
# Usage: bash scripts/quickstart.sh [SCENARIO] [extra quadftc trial options]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/setup_env.sh")"
scenario="${1:-flight_quad_x_rotor1_loss50}"
shift || true
cd "$root"
exec "$venv/bin/quadftc" trial "$scenario" --engine ros --out runs "$@"
