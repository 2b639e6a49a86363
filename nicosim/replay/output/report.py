"""What a finished replay writes across participants: the figures, ``summary.json`` and the
page a researcher reads first, ``index.html`` (:mod:`nicosim.replay.output.page`; ``index.md`` the
same in Markdown).

:func:`write_outputs` does it all; :func:`write_summary_page` writes ``OUT/index.md`` with the
run's provenance, the numbers of :mod:`nicosim.replay.output.summary` and the figures of
:mod:`nicosim.replay.output.figures`. Every file name is one of :mod:`nicosim.replay.log`'s.

When real annotators have rated the replay (``nicosim annotate``, :mod:`nicosim.web`), their
measures go beside the simulated annotators' (``summary.json``'s ``real_annotators``, both
pages) and Fig. 9 is drawn from them; :func:`refresh_outputs` rewrites the summary of a finished
replay from its logs when new ratings come in.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from affect.errors import InvalidInput
from affect.expression.appropriateness import AppropriatenessOracle
from affect.io import SaveFileError, atomic_write, write_json
from nicosim.cache.models import Models
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.story import Story
from nicosim.replay.conditions import FacePolicy
from nicosim.replay.config import ReplayConfig
from nicosim.replay.log import (
    APPROPRIATENESS_PNG,
    EYES_MP4,
    INDEX_HTML,
    INDEX_MD,
    LOG_JSONL,
    MOOD_GRID_PNG,
    MOOD_PNG,
    SUMMARY_JSON,
    VIDEO_MP4,
    DialogueRow,
)
from nicosim.replay.output.criteria import empathy_sentences
from nicosim.replay.output.figures import plot_appropriateness, plot_mood_grid
from nicosim.replay.output.page import (
    DIALOGUE_HEADER,
    ONLINE,
    FacesLabels,
    dialogue_table,
    faces_labels,
    gallery_of,
    measure_rows,
    text_of,
)
from nicosim.replay.output.summary import (
    evaluation_summary,
    mood_summary,
    stored_figures,
    timing_summary,
)
from nicosim.replay.run import face_record
from nicosim.words import counted

__all__ = [
    "provenance",
    "refresh_outputs",
    "rounded",
    "saved_real_annotators",
    "settings_of",
    "write_outputs",
    "write_summary_page",
]


def provenance() -> dict[str, str | None]:
    """The package version and, in a git checkout, its commit (``+dirty`` with local edits)."""
    import subprocess

    import nicosim
    from nicosim.paths import repo_root

    commit = None
    root = repo_root()
    if root is not None and (root / ".git").exists():
        try:
            git = ["git", "-C", str(root)]
            commit = subprocess.run(
                [*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True, timeout=10
            ).stdout.strip()
            dirty = subprocess.run(
                [*git, "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                check=True,
                timeout=10,
            ).stdout.strip()
            commit += "+dirty" if dirty else ""
        except (OSError, subprocess.SubprocessError):
            commit = None
    return {"version": nicosim.__version__, "git_commit": commit or None}


def rounded(value: Any) -> str:
    """A figure as the console prints it: two decimals (0.70, not 0.7000000000000001)."""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.2f}"
    return "-" if value is None else str(value)


def _fmt(value: Any) -> str:
    """A table cell: the page's text of the value (:func:`text_of`), pipes escaped."""
    return text_of(value).replace("|", "\\|").replace("\n", " ")


def _words(value: Any) -> str:
    """A nested value as a researcher reads it: ``a 1, b 2`` (``a: x; b: y`` for sentences)."""
    if isinstance(value, Mapping):
        parts = [(str(k).replace("_", " "), _words(v)) for k, v in value.items()]
        if not parts:
            return "-"
        if any(" " in v for _, v in parts):
            return "; ".join(f"{k}: {v}" for k, v in parts)
        return ", ".join(f"{k} {v}" for k, v in parts)
    return _fmt(value)


def settings_of(cfg: ReplayConfig) -> dict[str, Any]:
    """Every setting of ``cfg`` by its option, with its value (:meth:`ReplayConfig.described`):
    ``summary.json``'s ``settings`` and the first rows of the pages' "What was run"."""
    return {option: value for option, _, value in cfg.described()}


def _what_was_run(extra: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """One row per setting, nested ones in words (never dotted keys)."""
    return [(str(k), _words(v)) for k, v in extra.items()]


def _skipped_section(rows_by: Mapping[str, Sequence[DialogueRow]]) -> list[str]:
    """Every skipped dialogue, with its clip and the reason, or nothing when none was."""
    table = [
        (pid, r["phase"], int(r["index"]) + 1, r.get("clip") or "-", r.get("error") or "-")
        for pid, rows in rows_by.items()
        for r in rows
        if r["status"] != "ok"
    ]
    if not table:
        return []
    header = ["participant", "story", "#", "file", "reason"]
    return ["## Skipped dialogues", "", *_table(header, table), ""]


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]


def _votes(row: DialogueRow) -> str:
    votes = row.get("annotator_ratings")
    return "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"


def _link(out: Path, rel: str, text: str, image: bool = False) -> str:
    """A relative Markdown link (or image) to ``rel``, or a note that it was not written."""
    if not (out / rel).is_file():
        return f"*({text} not written)*"
    return f"![{text}]({rel})" if image else f"[{text}]({rel})"


def _face(out: Path, pid: str, face: str | None, shown: str | None) -> str | None:
    """The emotion a face shows, linked to its image where there is one."""
    if shown is None or not face or not (out / pid / face).is_file():
        return shown
    return f"[{shown}]({pid}/{face})"


def _participant_section(
    out: Path,
    pid: str,
    rows: Sequence[DialogueRow],
    s: Mapping[str, Any],
    real: Any = None,
    faces: str = ONLINE,
) -> list[str]:
    """A participant's section: what ``index.html`` has, with links for its thumbnails."""
    lines = [f"## {pid}", ""]
    links = [_link(out, f"{pid}/{VIDEO_MP4}", "story video")]
    if (out / pid / EYES_MP4).is_file():
        links.append(_link(out, f"{pid}/{EYES_MP4}", "what NICO saw"))
    lines += [" · ".join([*links, _link(out, f"{pid}/{LOG_JSONL}", "log")]), ""]
    lines += [*_table(["measure", "value"], measure_rows(s, faces)), ""]
    lines += [_link(out, f"{pid}/{MOOD_PNG}", f"{pid} mood", image=True), ""]
    table = dialogue_table(out, pid, rows, real, _face)
    return [*lines, "Every dialogue:", "", *_table(DIALOGUE_HEADER, table), ""]


def _gallery_section(out: Path) -> list[str]:
    """The face gallery beside the replay (``nicosim demo --out OUT/faces``), if it is there."""
    found = gallery_of(out)
    if found is None:
        return []
    lines = ["## NICO's face gallery", ""]
    lines += ["The five learned emotions and a mixed one, rendered by `nicosim demo`: "]
    video, index = found["video"], found["index"]
    lines[-1] += " · ".join(
        [
            _link(out, video or "-", "transitions between the emotions"),
            _link(out, index or "-", "the gallery's page"),
        ]
    )
    return [*lines, "", _link(out, found["sheet"] or "-", "NICO's face gallery", image=True), ""]


def _headline(
    o: Mapping[str, Any], ro: Mapping[str, Any], labels: FacesLabels | None = None
) -> list[str]:
    """The headline section: appropriateness before and after, kappa, skipped dialogues."""
    labels = labels or faces_labels(None)
    lines = ["## Headline", ""]
    lines += _table(
        ["evaluation story, fraction appropriate", "pre-trained actor", labels.faces],
        [
            ("participant", o["baseline_appropriateness"], o["appropriateness"]),
            (
                "mean annotator",
                o["baseline_annotator_appropriateness"],
                o["annotator_appropriateness"],
            ),
            *(
                [("mean real annotator", ro["baseline_appropriateness"], ro["appropriateness"])]
                if ro
                else []
            ),
        ],
    )
    lines += ["", f"{labels.change} (participant): {_fmt(o['improvement'])}; "]
    lines[-1] += f"Cohen's kappa, participant vs mean annotator: {_fmt(o['kappa'])}; "
    lines[-1] += f"skipped dialogues: {o['skipped']}"
    lines[-1] += " (listed below)." if o["skipped"] else "."
    if ro:
        lines[-1] += f" Real annotators: kappa {_fmt(ro['kappa'])}, Fleiss' kappa "
        lines[-1] += f"{_fmt(ro['fleiss_kappa'])} (details in {INDEX_HTML})."
    return lines


def write_summary_page(
    out_dir: str | os.PathLike[str],
    rows_by_participant: Mapping[str, Sequence[DialogueRow]],
    summary: Mapping[str, Any],
    extra: Mapping[str, Any],
    real: Mapping[str, Any] | None = None,
    oracle: Mapping[str, Any] | None = None,
    policy: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``out_dir/index.md`` (atomically): provenance, headline numbers, figures, and a
    section per participant. Links and images are relative and name only files that exist.

    Args:
        out_dir: the replay's output folder.
        rows_by_participant: each participant's log rows.
        summary: :func:`evaluation_summary` of those rows.
        extra: what was run (settings, seed, timings, model provenance), shown as a table
            of a row per key; nested mappings are written out in words.
        real: the real annotators' measures (:func:`nicosim.web.results.results_of`).
        oracle: the appropriateness oracle's document: what "appropriate" means, in words.
        policy: the custom face policy that produced the faces
            (:func:`nicosim.replay.run.face_record`'s), or None: the labels say so.

    Returns:
        The page's path.
    """
    out = Path(out_dir)
    o = summary["overall"]
    labels = faces_labels(policy)
    ro = real["overall"] if real is not None and "overall" in real else {}
    lines = ["# NICO story replay", ""]
    lines += [
        f"{counted(o['participants'], 'synthetic participant')} told NICO a training story "
        f"({labels.intro}), then an evaluation story rated by the "
        "participant and by simulated annotators.",
        "",
    ]
    lines += ["## What was run", "", *_table(["setting", "value"], _what_was_run(extra)), ""]
    lines += _headline(o, ro, labels)
    lines += ["", _link(out, APPROPRIATENESS_PNG, "appropriateness", image=True), ""]
    lines += [_link(out, MOOD_GRID_PNG, "mood of every participant", image=True), ""]
    lines += _gallery_section(out)
    if oracle is not None:
        lines += ['## What "appropriate" means', ""]
        lines += [f"- {s}" for s in empathy_sentences(oracle)]
        lines += ["", f"(The faces and the table: {INDEX_HTML}.)", ""]
    lines += _skipped_section(rows_by_participant)
    for pid, rows in rows_by_participant.items():
        s = summary["participants"][pid]
        lines += _participant_section(out, pid, rows, s, real, labels.faces)
    path = out / INDEX_MD
    with atomic_write(path, mode="w") as fh:
        fh.write("\n".join(lines))
    return path


def write_outputs(
    out: Path,
    rows_by: Mapping[str, Sequence[DialogueRow]],
    users: list[SyntheticUser],
    stories: tuple[Story, Story],
    models: Models,
    cfg: ReplayConfig,
    oracle: AppropriatenessOracle,
    seconds: dict[str, float],
    face: FacePolicy | None = None,
    real: Mapping[str, Any] | None = None,
) -> Path:
    """Write the figures, ``summary.json``, ``index.md`` and ``index.html``; print the headline;
    return the HTML page (``real``: the real annotators' measures to show, if any).

    Every setting of ``cfg``, by option (:meth:`ReplayConfig.described`), goes into
    ``summary.json`` (``settings``) and the pages' "What was run" table; a custom face
    ``policy`` (run_replay's ``face=``) goes there too, by name and its own description
    (``summary.json``'s ``face_policy``), and the pages' labels say it produced the faces.
    """
    policy = face_record(face)
    summary = evaluation_summary(rows_by)
    timing = timing_summary(rows_by)
    settings = settings_of(cfg)
    plot_mood_grid(rows_by, out / MOOD_GRID_PNG)
    built = provenance()
    extra: dict[str, Any] = {
        "nicosim": f"version {built['version']}"
        + (f", git commit {built['git_commit']}" if built["git_commit"] else ""),
        **settings,
        **({"face policy": _policy_words(policy)} if policy else {}),
        "participants": {u.pid: f"actor {u.actor}: {u.profile.description}" for u in users},
        "stories": {s.title: f"{counted(len(s), 'dialogue')}, {s.seconds:.1f} s" for s in stories},
        "online learning": {k.replace("_", " "): v for k, v in asdict(cfg.learner).items()},
        "models": {
            "perception": str(models.perception),
            "perception (held-out actors; real face: the astronaut clip)": models.metrics,
            "perception GWR": str(models.perception_gwr),
            "pre-trained actor": str(models.agent),
        },
        "seconds": seconds,
        "timing": timing,
    }
    doc = {
        "evaluation": summary,
        "mood": mood_summary(rows_by),
        "timing": timing,
        "seconds": seconds,
        "oracle": oracle.to_json(),
        "config": cfg.to_json(),
        "settings": settings,
        **({"face_policy": policy} if policy else {}),
        "nicosim": built,
        "models": {k: str(v) if isinstance(v, Path) else v for k, v in asdict(models).items()},
        "run": extra,
    }
    page = _write_pages(out, rows_by, doc, real)
    _print_headline(summary, doc["mood"], timing, policy)
    return page


def _policy_words(policy: Mapping[str, Any]) -> str:
    """A custom face policy as "What was run" shows it: its name, then its description."""
    described = f": {policy['description']}" if policy.get("description") else ""
    return f"{policy['name']} (it produced NICO's faces){described}"


def _print_headline(
    summary: Mapping[str, Any],
    mood: Mapping[str, Any],
    timing: Mapping[str, Any],
    policy: Mapping[str, Any] | None = None,
) -> None:
    if mood["mixed_share"] is not None:
        print(
            f"mood: mixed in {rounded(mood['mixed_share'])} of the dialogues after the first; "
            f"the previous dialogue's emotion keeps {rounded(mood['carry'])} of the next mood",
            file=sys.stderr,
        )
    overall = summary.get("overall", {})
    after = f"with the face policy {policy['name']}" if policy else "after online training"
    print(
        "evaluation appropriateness (participants): pre-trained "
        f"{rounded(overall.get('baseline_appropriateness'))}, {after} "
        f"{rounded(overall.get('appropriateness'))}; kappa {rounded(overall.get('kappa'))}; "
        f"realtime factor {rounded(timing.get('realtime_factor'))}",
        file=sys.stderr,
    )


def saved_real_annotators(out: Path) -> dict[str, Any] | None:
    """The real annotators' measures the replay's ``summary.json`` in ``out`` holds (what
    ``nicosim annotate --results`` put there), or None: a resumed replay, whose faces are the
    same, keeps showing them."""
    from affect.io import read_json

    path = out / SUMMARY_JSON
    try:
        doc = read_json(path) if path.is_file() else None
    except SaveFileError:
        return None
    real = doc.get("real_annotators") if isinstance(doc, dict) else None
    return real if isinstance(real, dict) else None


def _write_pages(
    out: Path,
    rows_by: Mapping[str, Sequence[DialogueRow]],
    doc: dict[str, Any],
    real: Mapping[str, Any] | None,
) -> Path:
    """Fig. 9, ``summary.json`` and both pages, with the real annotators' measures if any
    (given by the caller: the browser study sits above the replay)."""
    from nicosim.replay.output.page import write_html_page

    summary, extra = doc["evaluation"], doc.get("run", {})
    real = dict(real) if real is not None else None
    doc.pop("real_annotators", None)
    if real is not None:
        doc["real_annotators"] = real
    ro = real.get("overall") if real is not None else None
    if ro is not None and real is not None and real["annotators"]["included"]:
        # Fig. 9 from the real annotators once one of them counts.
        label = f"mean real annotator (n={len(real['annotators']['included'])})"
        per = {p: v["appropriateness"] for p, v in real["participants"].items()}
        plot_appropriateness(rows_by, out / APPROPRIATENESS_PNG, ro["kappa"], per, label)
    else:
        plot_appropriateness(rows_by, out / APPROPRIATENESS_PNG, summary["overall"]["kappa"])
    write_json(out / SUMMARY_JSON, stored_figures(doc))
    oracle, policy = doc.get("oracle"), doc.get("face_policy")
    write_summary_page(out, rows_by, summary, extra, real, oracle, policy)
    return write_html_page(out, rows_by, summary, _what_was_run(extra), real, oracle, policy)


def refresh_outputs(out: str | os.PathLike[str], real: Mapping[str, Any] | None = None) -> Path:
    """Rewrite the summary of the finished replay in ``out`` from its logs (after new real
    ratings, say): Fig. 9, ``summary.json``, ``index.md`` and ``index.html``, with ``real``,
    the real annotators' measures (:func:`nicosim.web.results.results_of`), if given.

    Raises:
        InvalidInput: no finished replay there.
        FolderInUse: a replay runs in ``out`` (its summary is then not touched).
    """
    from affect.io import read_json
    from nicosim.folders import check_folder_kind, hold_folder
    from nicosim.replay.log import read_log

    root = Path(out)
    check_folder_kind(root, "replay")  # a study's summary.json is not a replay's
    path = root / SUMMARY_JSON
    if not path.is_file():
        raise InvalidInput(f"{root}: no finished replay here ({SUMMARY_JSON} is missing)")
    doc = read_json(path)
    if not isinstance(doc, dict) or "evaluation" not in doc:
        raise InvalidInput(f"{path}: not a replay summary")
    pids = list(doc["evaluation"]["participants"])
    with hold_folder(root):
        rows_by = {p: read_log(root / p / LOG_JSONL) for p in pids}
        doc["evaluation"] = evaluation_summary(rows_by)
        return _write_pages(root, rows_by, doc, real)
