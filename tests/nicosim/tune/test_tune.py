"""``nicosim tune`` with tiny trials: TPE on Dask, a journal file or a database, the report, a
resume that continues the same study (redoing a trial a killed tuning left running), the same
study from the same seed, settings that contradict the study refused."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

from nicosim.cli import main
from nicosim.tune.objectives import expression_config, perception_configs
from nicosim.tune.space import SPACES, defaults

EXPR = ["--episodes", "40", "--quiet"]


def _trials(out: Path) -> list[dict[str, Any]]:
    with (out / "trials.csv").open() as fh:
        return list(csv.DictReader(fh))


def _study(out: Path) -> Any:
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    storage = JournalStorage(JournalFileBackend(str(out / "tune.journal")))
    return optuna.load_study(study_name="expression", storage=storage)


def test_the_spaces_start_from_the_projects_defaults() -> None:
    from affect.expression.ddpg import DDPGConfig
    from affect.perception.mccnn import MCCNNConfig
    from affect.perception.training import TrainConfig
    from nicosim.training.perception import PerceptionTraining
    from nicosim.tune.run import TuneConfig

    for space in SPACES.values():
        assert all(p.contains(p.default) for p in space), space
    got = expression_config(defaults(SPACES["expression"]), 0, 1000).to_dict()
    assert got == pytest.approx(DDPGConfig().to_dict())
    # The perception a tuning starts from is the one `nicosim train perception` trains.
    trained = PerceptionTraining(Path("unused"))
    settings = TuneConfig(kind="perception").identity()
    assert (settings["vision"], settings["audio_swap"]) == (trained.vision, trained.audio_swap)
    train, net = perception_configs(defaults(SPACES["perception"]), 0, settings)
    assert train == TrainConfig(threads=1, audio_swap=trained.audio_swap)
    assert net == MCCNNConfig(vision=trained.vision)


def test_bad_options_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "t")
    assert main(["tune", "expression", "--out", out, "--trials", "0"]) == 2
    assert main(["tune", "expression", "--out", out, "--storage", "tune.db"]) == 2
    assert main(["tune", "expression", "--out", out, "--scheduler", "10.0.0.1:8786"]) == 2
    assert main(["tune", "perception", "--out", out, "--actors", "1"]) == 2
    assert main(["tune", "perception", "--out", out, "--statements", "3"]) == 2
    assert main(["tune", "perception", "--out", out, "--data", str(tmp_path / "none")]) == 2
    assert main(["tune", "perception", "--out", out, "--audio-swap", "1"]) == 2
    err = capsys.readouterr().err
    assert "--trials must be >= 1" in err and "expected a database URL" in err
    assert "--actors must be in 2..99" in err and "--statements must be 1 or 2" in err
    assert f"--data {tmp_path / 'none'}" in err
    assert "--audio-swap must be in [0, 1), got 1.0" in err
    assert not (tmp_path / "t" / "tune.journal").exists()  # no study left by bad input


@pytest.mark.slow
def test_tune_expression_reports_and_resumes(tmp_path: Path) -> None:
    from nicosim.tune.space import suggest

    out = tmp_path / "expr"
    argv = ["tune", "expression", "--out", str(out), *EXPR]
    assert main([*argv, "--trials", "2"]) == 0
    first = _trials(out)
    assert [r["state"] for r in first] == ["COMPLETE", "COMPLETE"]
    assert first[0]["default"] == "True"  # the project's configuration is trial 0
    best = json.loads((out / "best.json").read_text())
    assert best["best"]["value"] == max(float(r["value"]) for r in first)
    assert best["best"]["config"]["noise_decay_episodes"] == 32  # 80 % of the episodes
    assert best["default"]["trial"] == 0 and (out / "trials.png").stat().st_size > 10_000
    # A tuning killed mid-trial leaves it RUNNING in the journal (as a process that dies does).
    study = _study(out)
    stale = study.ask()
    stale_params = suggest(stale, SPACES["expression"])
    del study
    assert main([*argv, "--trials", "3"]) == 0
    rows = _trials(out)
    assert rows[:2] == first  # the same study, continued
    assert rows[2]["number"] == str(stale.number) and rows[2]["state"] == "FAIL"
    redo = rows[3]
    assert redo["state"] == "COMPLETE" and len(rows) == 4  # its configuration, run again
    assert {k: redo[k] for k in stale_params} == {k: str(v) for k, v in stale_params.items()}
    assert json.loads((out / "best.json").read_text())["trials"]["ran_now"] == 1
    assert main([*argv, "--trials", "3"]) == 0  # nothing left to do
    assert len(_trials(out)) == 4
    # Other settings would mix incomparable trials: refused, naming them.
    assert main(["tune", "expression", "--out", str(out), "--episodes", "50", "--quiet"]) == 2


@pytest.mark.slow
def test_a_database_study_equals_a_journal_study_of_the_same_seed(tmp_path: Path) -> None:
    import optuna

    url = f"sqlite:///{tmp_path / 'tune.db'}"
    db, journal = tmp_path / "db", tmp_path / "journal"
    common = ["--trials", "3", "--workers", "1", "--sampler-seed", "7", *EXPR]
    assert main(["tune", "expression", "--out", str(db), "--storage", url, *common]) == 0
    assert main(["tune", "expression", "--out", str(journal), *common]) == 0
    stored = optuna.load_study(study_name="expression", storage=url)
    assert [t.state.name for t in stored.trials] == ["COMPLETE"] * 3
    assert not (db / "tune.journal").exists()
    assert json.loads((db / "best.json").read_text())["storage"] == url
    drop = ("seconds",)
    same = [{k: v for k, v in r.items() if k not in drop} for r in _trials(db)]
    assert same == [{k: v for k, v in r.items() if k not in drop} for r in _trials(journal)]


@pytest.mark.slow
def test_tune_perception_on_tiny_synthetic_actors(tmp_path: Path) -> None:
    out = tmp_path / "perc"
    argv = [
        "tune",
        "perception",
        "--out",
        str(out),
        "--trials",
        "2",
        "--actors",
        "2",
        "--statements",
        "1",
        "--epochs-vision",
        "1",
        "--epochs-audio",
        "1",
        "--epochs-joint",
        "1",
        "--workers",
        "1",
        "--quiet",
    ]
    assert main(argv) == 0
    rows = _trials(out)
    assert [r["state"] for r in rows] == ["COMPLETE", "COMPLETE"]
    assert all(0.0 <= float(r["value"]) <= 1.0 for r in rows)
    best = json.loads((out / "best.json").read_text())
    assert set(best["best"]["config"]) == {"train", "net"}
    assert best["best"]["config"]["net"]["feature_dim"] == 300  # the memories read 300-d
