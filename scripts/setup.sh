#!/usr/bin/env bash
# Installs everything nicosim needs on a fresh Debian machine; a second run takes a second.
#  - Debian packages for off-screen OpenGL (EGL on Mesa, OSMesa as the fallback), and
#    Chromium for the browser tests (Playwright drives it; no browser is downloaded), and
#    espeak-ng (speech: the astronaut clip of affect.data.real_face, the live participant's
#    fake microphone in the tests), and the story video's fonts: Chinese and Japanese
#    (fonts-droid-fallback, 7 MB; fonts-noto-cjk would be 91 MB) and FriBiDi, which PIL's
#    raqm layout loads to shape Arabic and Hebrew (DejaVu Sans, matplotlib's, has their letters)
#  - .venv in the repository root: the CPU build of torch first, then the project (editable)
#  - librosa's numba kernels compiled once, so no test or job pays for it
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

apt_packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6 chromium espeak-ng)
apt_packages+=(fonts-droid-fallback libfribidi0)
python_bin="${PYTHON:-$(command -v python3.11 || command -v python3)}"

missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
"$python_bin" -m venv --help >/dev/null 2>&1 || missing+=(python3-venv python3-pip)
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# The FER2013 network's weights (affect.perception.fer2013): fetched once, checked by sha256.
fer_sha="59534287fdfb125e30a94400296c25ea9f5d706fca93dd8adbbbed916799ea0e"
fer_file="${NICOSIM_WEIGHTS:-${XDG_CACHE_HOME:-$HOME/.cache}/nicosim/weights}/fer2013_mini_xception.hdf5"
fer_ok() { [ -f "$fer_file" ] && [ "$(sha256sum "$fer_file" | cut -d' ' -f1)" = "$fer_sha" ]; }

stamp=".venv/.setup-stamp"
want="$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && [ -x .venv/bin/nicosim ] && fer_ok; then
  exit 0
fi

[ -x .venv/bin/python ] || "$python_bin" -m venv .venv
export PIP_DISABLE_PIP_VERSION_CHECK=1
echo "[setup] installing torch==2.13.0 (CPU build) first"
.venv/bin/python -m pip install -q "torch==2.13.0"
echo "[setup] installing nicosim and its dependencies into .venv"
# Only the dev extra: the "bench" extra (stable-baselines3, for bench_expression.py) stays
# opt-in, `pip install -e ".[bench]"`, so the test setup stays lean.
.venv/bin/python -m pip install -q -e ".[dev]"
echo "[setup] compiling librosa's and the GWR's numba kernels once (cached on disk)"
.venv/bin/python - <<'PY'
import numpy as np
import librosa
librosa.feature.melspectrogram(y=np.zeros(8000, np.float32), sr=16000, n_fft=1024,
                               hop_length=125, win_length=160, window="hamming", n_mels=64)
from affect.gwr import GWR, GWRConfig
for dtype in ("float32", "float64"):
    x = np.random.default_rng(0).normal(size=(40, 8)).astype(dtype)
    GWR(8, GWRConfig(num_labels=2, dtype=dtype), seed=0).fit(x, np.arange(40) % 2, epochs=2)
PY
fer_ok || .venv/bin/python scripts/fetch_fer2013.py "$fer_file"
echo "$want" > "$stamp"
echo "[setup] done"
