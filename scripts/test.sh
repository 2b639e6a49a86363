#!/usr/bin/env bash
# Runs the whole test suite (installs what it needs first). Extra arguments go to pytest,
# e.g. `scripts/test.sh -m "not slow"` for the quick subset. Tests run in two pytest-xdist worker
# processes (NICOSIM_TEST_WORKERS; `-n 0` runs them in this process): the browser, server and
# cluster tests spend much of their time waiting, and the other worker uses that time.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
exec .venv/bin/python -m pytest -n "${NICOSIM_TEST_WORKERS:-2}" "$@"
