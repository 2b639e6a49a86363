#!/usr/bin/env bash
# Mutation testing of the core modules with mutmut (not part of CI: it takes a while).
#
#   bash scripts/mutation.sh                 # every module below
#   bash scripts/mutation.sh rewards io      # some of them (by the short names below)
#
# For each module, a copy of the tree (affect/, nicosim/, tests/, assets/, renders/,
# pyproject.toml) goes into $MUTATION_DIR/<name>/ (default /tmp/nicosim-mutation) with a
# [tool.mutmut] section that mutates that one module and selects the tests that cover it (the
# quick ones: `-m "not slow"`). mutmut runs each mutant against the tests that reached the
# mutated function, stopping at the first failure (-x). Results are kept there, so a second run
# only re-tests what changed. It prints, per module, one JSON line
#   {"module": ..., "mutants": n, "killed": k, "survived": s, "no tests": t, ..., "score": ...}
# (score: mutants caught, by a failing, hanging or crashing test, over those checked)
# and the diff of every survivor. MUTATION_CHILDREN sets mutmut's parallel children (default 1:
# the machine has 2 cores).
#
# What mutmut does not mutate: module-level constants (tables such as EXPRESSION_TABLE) and
# decorated functions, so not the numba-compiled GWR step in affect/gwr/kernels.py; its
# undecorated kernel_params is mutated (module `kernels`), and the compiled functions by
# scripts/mutation_numba.py (module `kernels-jit`: ast mutations, tests run with the JIT off). "no tests" mutants are in code
# only run at import time (e.g. a table computed when the module loads) or not reached by the
# selected tests; they count as not killed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="${PYTHON:-$root/.venv/bin/python}"
[[ -x "$py" ]] || py="$(command -v python3)"
work="${MUTATION_DIR:-${TMPDIR:-/tmp}/nicosim-mutation}"
children="${MUTATION_CHILDREN:-1}"

# name | module | tests (pytest paths or node ids, space-separated)
MODULES=(
    "rewards|affect/expression/rewards.py|tests/affect/expression/test_rewards.py"
    "appropriateness|affect/expression/appropriateness.py|tests/nicosim/replay/test_raters.py"
    "summary|nicosim/replay/output/summary.py|tests/nicosim/replay/test_replay_outputs.py"
    "wavelet|nicosim/wavelet.py|tests/nicosim/test_wavelet.py tests/affect/expression/test_rewards.py"
    "io|affect/io.py|tests/affect/test_atomic_write.py tests/affect/test_affect_errors.py tests/nicosim/test_render_io.py"
    "gwr|affect/gwr/network.py|tests/affect/gwr/test_gwr.py tests/affect/gwr/test_gwr_reference.py tests/affect/gwr/test_gwr_errors.py"
    "kernels|affect/gwr/kernels.py|tests/affect/gwr/test_gwr_reference.py tests/affect/gwr/test_gwr.py"
    # The numba-compiled GWR step itself, by scripts/mutation_numba.py (JIT off, plain Python).
    "kernels-jit|affect/gwr/kernels.py|tests/affect/gwr/test_gwr_reference.py tests/affect/gwr/test_gwr_errors.py tests/affect/gwr/test_gwr.py::test_queries_of_a_small_network_match_brute_force tests/affect/gwr/test_gwr.py::test_nodes_without_labels_are_minus_one_and_the_vector_keeps_every_label tests/affect/gwr/test_gwr.py::test_no_edge_outlives_max_age tests/affect/gwr/test_gwr.py::test_stamp_rebase_keeps_edge_ages tests/affect/gwr/test_gwr.py::test_step_clock_rebase_keeps_edge_ages tests/affect/gwr/test_gwr.py::test_training_rebases_win_counters_without_changing_anything tests/affect/gwr/test_gwr.py::test_node_count_never_exceeds_the_bound"
)

selected=("$@")
want() {
    [[ ${#selected[@]} -eq 0 ]] && return 0
    local s
    for s in "${selected[@]}"; do [[ "$s" == "$1" ]] && return 0; done
    return 1
}

"$py" -c "import mutmut" 2>/dev/null || {
    echo "mutation.sh: mutmut is not installed; pip install -e '.[mutation]'" >&2
    exit 2
}

for entry in "${MODULES[@]}"; do
    IFS='|' read -r name module tests <<<"$entry"
    want "$name" || continue
    dest="$work/$name"
    mkdir -p "$dest"
    # A fresh copy of the sources and tests (mutmut's results in mutants/ are kept).
    rm -rf "$dest/affect" "$dest/nicosim" "$dest/tests" "$dest/assets" "$dest/renders"
    (cd "$root" && tar cf - --exclude=__pycache__ affect nicosim tests assets renders pyproject.toml) |
        tar xf - -C "$dest"
    existing=()
    for t in $tests; do [[ -e "$dest/${t%%::*}" ]] && existing+=("$t"); done
    if [[ "$name" == kernels-jit ]]; then
        echo "== $name: $module (numba functions) against ${existing[*]}" >&2
        "$py" "$root/scripts/mutation_numba.py" "$dest" "$module" -m "not slow" "${existing[@]}"
        continue
    fi
    "$py" - "$dest/pyproject.toml" "$module" "${existing[@]}" <<'EOF'
import json
import sys

path, module, *tests = sys.argv[1:]
section = f"""
[tool.mutmut]
source_paths = ["affect", "nicosim"]
only_mutate = [{json.dumps(module)}]
also_copy = ["assets", "renders"]
pytest_add_cli_args = ["-p", "no:cacheprovider", "-m", "not slow"]
pytest_add_cli_args_test_selection = {json.dumps(tests)}
"""
with open(path, "a", encoding="utf-8") as fh:
    fh.write(section)
EOF
    echo "== $name: $module against ${existing[*]}" >&2
    (
        cd "$dest"
        # PYTHONPATH cleared: the tests must import the mutated copy, not the checkout.
        PYTHONPATH='' MUJOCO_GL="${MUJOCO_GL:-egl}" "$py" -m mutmut run --max-children "$children" \
            >"$dest/run.log" 2>&1 || { tail -20 "$dest/run.log" >&2; exit 1; }
        "$py" - "$name" "$module" <<'EOF'
import json
import subprocess
import sys
from pathlib import Path

from mutmut.stats import status_by_exit_code

name, module = sys.argv[1:]
meta = json.loads(Path("mutants", module + ".meta").read_text())
status = {k: status_by_exit_code[c] for k, c in meta["exit_code_by_key"].items()}
# A mutant is caught when a test failed, hung (timeout) or crashed (segfault).
caught = sum(s in ("killed", "timeout", "segfault") for s in status.values())
counted = [s for s in status.values() if s not in ("skipped", "not checked")]
counts = {s: sum(v == s for v in status.values()) for s in sorted(set(status.values()))}
score = round(caught / len(counted), 3) if counted else None
print(json.dumps({"module": module, "mutants": len(status), **counts, "score": score}))
for k, s in status.items():
    if s not in ("killed", "timeout", "segfault", "skipped"):
        diff = subprocess.run(
            [sys.executable, "-m", "mutmut", "show", k], capture_output=True, text=True
        ).stdout
        print(f"  {s}: {k}")
        for line in diff.splitlines():
            if line[:1] in "+-" and line[:3] not in ("+++", "---"):
                print(f"      {line}")
EOF
    )
done
