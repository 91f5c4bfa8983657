#!/usr/bin/env bash
# The main job from a clean clone: set-up (idempotent), then the built-in braking scenario
# (5.56 km/h, wet 4 s then dry 4 s) in real time with simulator, brake controller, timing
# monitor and recorder; it records the run, writes the report and prints the timing summary.
# Extra arguments go to `rig up` (see `rig up --help`), e.g. --mode lockstep --output runs/x.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
set +u; source scripts/env.sh; set -u
exec rig up "$@"
