#!/usr/bin/env bash
# The main job on the embedded default: no data set, no network, no GPU.
# `nicosim demo` writes the gallery of NICO's emotions into out/faces/ (or the --out folder's
# faces/) first, so the replay's pages link it; then `nicosim replay`: six synthetic
# participants tell NICO a training and an evaluation story; open out/index.html. The first
# run trains and caches the models (~/.cache/nicosim); a run that was interrupted continues
# where it stopped, a finished one only refreshes its pages (--resume-if-any: --resume alone
# refuses a folder with no replay to continue).
# Extra arguments go to `nicosim replay` (see `nicosim replay --help`).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# The gallery goes beside the replay: into its --out folder when one is given.
out=out
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[i]}" in
    --out) out="${args[i + 1]:-out}" ;;
    --out=*) out="${args[i]#--out=}" ;;
  esac
done
.venv/bin/nicosim demo --out "$out/faces"
.venv/bin/nicosim replay --out out --resume-if-any "$@"
