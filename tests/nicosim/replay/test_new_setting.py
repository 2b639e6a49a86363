"""A new replay setting is one field and one ``OPTIONS`` line (docs/design.md): added to a copy
of the package, it reaches ``nicosim replay``, ``nicosim study``, the study file,
``settings.json``, ``--resume`` and the summary's "What was run", with its help's default
and its bounds, and nothing else is edited."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

from tests.support import ROOT

FIELD = """    rated_fraction: float = 0.5
"""
NEW_FIELD = (
    FIELD
    + '''    fake_setting: int = 7
    """A setting that exists only in this test."""
'''
)
OPTION = """OPTIONS: Final[tuple[Option, ...]] = (
"""
NEW_OPTION = (
    OPTION
    + """    Option(
        "--fake-setting",
        "learner.fake_setting",
        "a setting of this test (default {default})",
        least=0,
        most=9,
        study=True,
    ),
"""
)

SCRIPT = textwrap.dedent(
    """
    import contextlib, io, json, sys
    from pathlib import Path

    from nicosim.cli import main
    from nicosim.replay.config import ReplayConfig, read_settings, write_settings
    from nicosim.study.config import load_study, study_from_options

    out = Path(sys.argv[1])
    helps = {}
    for command in ("replay", "study"):
        text = io.StringIO()
        with contextlib.redirect_stdout(text), contextlib.suppress(SystemExit):
            main([command, "--help"])
        helps[command] = " ".join(text.getvalue().split())
    config = ReplayConfig.from_options({"fake_setting": 3})
    write_settings(out, config)
    saved = read_settings(out)
    described = dict((o, v) for o, _, v in saved.described())
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["replay", "--out", str(out), "--resume", "--fake-setting", "4"])
        bound = main(["replay", "--out", str(out / "new"), "--fake-setting", "10"])
    (out / "study.toml").write_text("format = 2\\n[replay.learner]\\nfake_setting = 5\\n")
    from_file = load_study(out / "study.toml").replay.learner.fake_setting
    over_file = study_from_options(out / "study.toml", replay={"fake_setting": 2})
    print(json.dumps({
        "replay_help": "--fake-setting N a setting of this test (default 7)" in helps["replay"],
        "study_help": "--fake-setting N a setting of this test (default 7)" in helps["study"],
        "field": config.learner.fake_setting,
        "settings": json.loads((out / "settings.json").read_text())["config"]["learner"],
        "saved": saved.learner.fake_setting,
        "described": described.get("--fake-setting"),
        "resume": [code, bound, err.getvalue()],
        "study_file": from_file,
        "study_options": over_file.replay.learner.fake_setting,
    }))
    """
)


def test_a_new_setting_is_one_field_and_one_option_line(tmp_path: Path) -> None:
    copy = tmp_path / "src"
    shutil.copytree(
        ROOT / "nicosim", copy / "nicosim", ignore=shutil.ignore_patterns("__pycache__")
    )
    config = copy / "nicosim" / "replay" / "config.py"
    text = config.read_text(encoding="utf-8")
    assert text.count(FIELD) == 1 and text.count(OPTION) == 1, "the table moved: update the test"
    config.write_text(text.replace(FIELD, NEW_FIELD).replace(OPTION, NEW_OPTION))
    out = tmp_path / "out"
    out.mkdir()
    env = os.environ | {"PYTHONPATH": f"{copy}{os.pathsep}{ROOT}"}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(out)],
        env=env,
        cwd=tmp_path,  # not the checkout, whose nicosim would come first
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    import json

    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got["replay_help"] and got["study_help"]
    assert (got["field"], got["settings"]["fake_setting"], got["saved"]) == (3, 3, 3)
    assert got["described"] == 3  # the summary's "What was run", by its option
    code, bound, err = got["resume"]
    assert (code, bound) == (2, 2)
    assert "--fake-setting 4 contradicts the replay in" in err  # the CLI names it by flag
    assert "saved with --fake-setting 3" in err
    assert "--fake-setting must be <= 9, got 10" in err
    assert (got["study_file"], got["study_options"]) == (5, 2)
