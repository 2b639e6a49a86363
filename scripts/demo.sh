#!/usr/bin/env bash
# The main job on the embedded default: no data set, no network, no GPU.
# Extra arguments go to `nicosim demo` (see `nicosim demo --help`).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
exec .venv/bin/nicosim demo --out out "$@"
