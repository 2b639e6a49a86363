#!/usr/bin/env bash
# Runs the whole test suite (installs what it needs first). Extra arguments go to pytest,
# e.g. `scripts/test.sh -m "not slow"` for the quick subset.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
exec .venv/bin/python -m pytest "$@"
