"""The replay's outputs (``nicosim.replay.output``): the story video, the figures, kappa, the
summary, the pages (Markdown and HTML) and their words."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import av
import cv2
import numpy as np
import pytest
import soxr

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.emotions import EMOTIONS
from affect.expression.layout import preset
from affect.media import read_audio, write_mp4
from nicosim.replay.log import APPROPRIATENESS_PNG, MOOD_GRID_PNG, MOOD_PNG, VIDEO_MP4
from nicosim.replay.output.figures import plot_appropriateness, plot_mood_evolution, plot_mood_grid
from nicosim.replay.output.report import write_summary_page
from nicosim.replay.output.summary import (
    STAGES,
    cohen_kappa,
    evaluation_summary,
    mean_annotator_votes,
    timing_summary,
)
from nicosim.replay.output.video import SKIPPED_S, SOUND_RATE, write_participant_video
from tests.support import log_row, log_story

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def clips(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A 1 s 25 fps 320x240 clip, a 1 s 30 fps 16:9 clip, and a corrupt one."""
    folder = tmp_path_factory.mktemp("clips")
    frames, audio = render_clip(
        SyntheticConfig(n_actors=1, duration_s=1.0, seed=0), 1, "happiness", 1, 1, 1
    )
    audio_48k = soxr.resample(audio, 16000, 48000)
    write_mp4(folder / "a.mp4", frames, 25.0, audio_48k, 48000)
    wide = [np.asarray(cv2.resize(f, (320, 180)), np.uint8) for f in frames]
    write_mp4(folder / "b.mp4", [*wide, *wide[:5]], 30.0, audio_48k, 48000)
    (folder / "bad.mp4").write_bytes(b"not a video at all" * 100)
    return {"a": folder / "a.mp4", "b": folder / "b.mp4", "bad": folder / "bad.mp4"}


def _decode(path: Path) -> list[np.ndarray]:
    with av.open(str(path)) as c:
        return [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]


def test_video(tmp_path: Path, clips: dict[str, Path]) -> None:
    rows = [
        log_row("P1", 0, "training", str(clips["a"]), code=preset("happiness").tolist()),
        log_row("P1", 1, "training", status="skipped", error="missing clip x.mp4"),
        log_row("P1", 2, "training", str(clips["b"]), code=preset("anger").tolist()),
        log_row("P1", 3, "evaluation", str(clips["bad"]), code=preset("sadness").tolist()),
    ]
    out = write_participant_video(rows, tmp_path / "story.mp4", progress=False)
    frames = _decode(out)
    skipped = round(SKIPPED_S * 25)
    # Clip (25 frames, or 1 s of the 30 fps clip) or grey panel, then 25 response frames.
    assert len(frames) == (25 + 25) + (skipped + 25) + (25 + 25) + (skipped + 25)
    assert frames[0].shape == (360, 640, 3)

    def face(i: int) -> np.ndarray:
        return frames[i][:240, 320:].astype(np.int16)

    def changed(i: int, j: int) -> int:  # pixels of the face panel that changed clearly
        return int((np.abs(face(i) - face(j)).max(axis=2) > 40).sum())

    def clip(i: int) -> np.ndarray:
        return frames[i][:240, :320].astype(np.int16)

    # The face stays neutral while the clip plays (a few pixels of coding noise on the LED
    # dots), and has changed once the response is over (about 350 pixels).
    assert changed(10, 0) < 30
    assert changed(49, 10) > 200
    # The skipped dialogue: a grey panel, the face as it was.
    mid_skip = 50 + skipped // 2
    assert np.abs(clip(mid_skip) - 96).mean() < 10
    assert changed(mid_skip, 49) < 30
    # The 16:9 clip is letterboxed: black bars above and below the picture.
    first_b = 50 + skipped + 25 + 5
    assert clip(first_b)[:20].mean() < 10 and clip(first_b)[100:140].mean() > 40
    # A corrupt clip is shown as skipped, not a crash.
    assert np.abs(clip(len(frames) - 30) - 96).mean() < 10
    # The sound track: each clip's voice while it plays, silence elsewhere, no drift.
    sound = read_audio(out, SOUND_RATE)
    assert abs(len(sound) - len(frames) * SOUND_RATE // 25) <= 2048  # AAC frame padding

    def rms(t0: float, t1: float) -> float:
        return float(np.sqrt(np.mean(sound[int(t0 * SOUND_RATE) : int(t1 * SOUND_RATE)] ** 2)))

    # Clip a plays in 0-1 s; then a response, the grey panel and its response (1-4.52 s);
    # clip b (the same voice) in 4.52-5.52 s; its response, the corrupt clip's grey panel and
    # the last response (5.52-9.04 s). Margins of 0.1 s allow for the AAC encoder's delay.
    voice = rms(0.1, 0.9)
    assert voice > 0.01
    assert rms(4.62, 5.42) == pytest.approx(voice, rel=0.1)
    for t0, t1 in ((1.1, 4.42), (5.62, 8.9)):
        assert rms(t0, t1) < 0.01 * voice


def test_mood_figures(tmp_path: Path) -> None:
    story = {"P1": log_story("P1"), "P2": log_story("P2")}
    plot_mood_evolution(story["P1"], tmp_path / "mood.png")
    plot_mood_grid(story, tmp_path / "grid.png")
    for name in ("mood.png", "grid.png"):
        data = (tmp_path / name).read_bytes()
        assert data.startswith(PNG_MAGIC)
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        assert image is not None and image.shape[0] > 200


@pytest.mark.parametrize("kappa", [0.51, None])
def test_appropriateness_figure(tmp_path: Path, kappa: float | None) -> None:
    story = {"P1": log_story("P1"), "P2": log_story("P2")}
    plot_appropriateness(story, tmp_path / "a.png", kappa)
    assert (tmp_path / "a.png").read_bytes().startswith(PNG_MAGIC)


def test_kappa_worked_example() -> None:
    # Wikipedia's example: 50 items, A yes & B yes 20, A yes & B no 5, A no & B yes 10,
    # both no 15: p_o = 0.7, p_e = 0.5 * 0.6 + 0.5 * 0.4 = 0.5, kappa = 0.4.
    a = [True] * 25 + [False] * 25
    b = [True] * 20 + [False] * 5 + [True] * 10 + [False] * 15
    assert cohen_kappa(a, b) == pytest.approx(0.4)
    assert cohen_kappa(a, a) == pytest.approx(1.0)
    assert cohen_kappa(a, [not x for x in a]) == pytest.approx(-1.0)


def test_kappa_undefined() -> None:
    assert cohen_kappa([True] * 4, [True] * 4) is None  # chance agreement is 1
    assert cohen_kappa([False] * 3, [False] * 3) is None
    assert cohen_kappa([], []) is None
    assert cohen_kappa([True] * 3, [False] * 3) == 0.0  # defined: p_e = 0
    assert cohen_kappa([True], [False]) == 0.0  # one item, one disagreement: defined too
    with pytest.raises(ValueError, match="equal-length"):
        cohen_kappa([True], [True, False])


def _hand_made() -> dict[str, list[dict[str, Any]]]:
    def ev(pid: str, step: int, rating: bool, mean: float, base: bool, base_mean: float) -> dict:
        row = log_row(pid, step, "evaluation", participant_rating=rating, annotator_mean=mean)
        row["baseline"].update(participant_rating=base, annotator_mean=base_mean)
        return row

    p1 = [log_row("P1", s, "training", reward=r) for s, r in enumerate((1.0, 0.0, 1.0))]
    # Exactly 5 of 10 annotators say appropriate: a tie is the mean annotator's yes.
    p1 += [ev("P1", 3, True, 0.5, False, 0.1), ev("P1", 4, False, 0.3, False, 0.2)]
    p1[3]["annotator_ratings"] = [True] * 5 + [False] * 5
    p2 = [log_row("P2", s, "training", reward=0.5) for s in range(3)]
    p2 += [ev("P2", 3, True, 0.6, True, 0.9), ev("P2", 4, True, 0.4, False, 0.5)]
    return {"P1": p1, "P2": p2}


def test_summary_numbers() -> None:
    rows = _hand_made()
    assert mean_annotator_votes(rows["P1"][3:]) == [True, False]  # 5 of 10 is a yes
    assert mean_annotator_votes(rows["P2"][3:]) == [True, False]
    assert mean_annotator_votes([*rows["P2"][:3], {"annotator_mean": None}]) == [True] * 3
    s = evaluation_summary(rows)
    json.dumps(s)  # plain JSON types
    p1, p2, o = s["participants"]["P1"], s["participants"]["P2"], s["overall"]
    assert p1["appropriateness"] == 0.5 and p2["appropriateness"] == 1.0
    assert p1["annotator_appropriateness"] == pytest.approx(0.4)
    assert p1["baseline_appropriateness"] == 0.0 and p2["baseline_appropriateness"] == 0.5
    assert p2["baseline_annotator_appropriateness"] == pytest.approx(0.7)
    assert p1["training_mean_reward"] == pytest.approx(2 / 3)
    assert p1["kappa"] == pytest.approx(1.0)  # [T, F] vs votes [T, F]
    assert p2["kappa"] == pytest.approx(0.0)  # [T, T] vs votes [T, F]
    assert o["appropriateness"] == pytest.approx(0.75)
    assert o["baseline_appropriateness"] == pytest.approx(0.25)
    assert o["improvement"] == pytest.approx(0.5)
    # Pooled: [T, F, T, T] vs [T, F, T, F]: p_o = 3/4, p_e = (3*2 + 1*2) / 16 = 1/2.
    assert o["kappa"] == pytest.approx(0.5)
    assert o["participants"] == 2 and o["evaluation_dialogues"] == 4


def test_summary_of_skips_and_of_nothing_rated() -> None:
    rows = _hand_made()
    # P1's second evaluation dialogue was skipped by the participant (a person's "skip"): the
    # annotators still rated it, but it is left out of the participant's measures and kappa.
    rows["P1"][4].update(participant_rating=None)
    rows["P2"][1].update(status="skipped", error="corrupt clip")
    s = evaluation_summary(rows)
    p1, o = s["participants"]["P1"], s["overall"]
    assert p1["appropriateness"] == 1.0 and p1["annotator_appropriateness"] == pytest.approx(0.4)
    assert p1["kappa"] is None  # one item left, both said yes
    # Pooled: [T, T, T] vs [T, T, F]: p_o = 2/3, p_e = (3*2 + 0*1) / 9, kappa = 0.
    assert o["kappa"] == pytest.approx(0.0)
    assert (p1["skipped"], s["participants"]["P2"]["skipped"], o["skipped"]) == (0, 1, 1)
    # A participant with nothing rated after training has no measures, and nothing fails.
    only_training = {"P1": rows["P1"][:3]}
    o = evaluation_summary(only_training)["overall"]
    assert o["appropriateness"] is None and o["kappa"] is None and o["improvement"] is None
    assert o["training_mean_reward"] == pytest.approx(2 / 3) and o["participants"] == 1
    for r in rows["P2"][3:]:
        r["baseline"].update(participant_rating=None)
    o = evaluation_summary({"P2": rows["P2"]})["overall"]
    assert o["appropriateness"] == 1.0 and o["improvement"] is None
    empty = evaluation_summary({})
    assert empty["participants"] == {}
    assert empty["overall"] == {
        "evaluation_dialogues": 0,
        "skipped": 0,
        "kappa": None,
        "participants": 0,
        "improvement": None,
    }


def test_timing_summary_numbers() -> None:
    assert timing_summary({"P1": [log_row("P1", 0, "training", status="skipped")]}) == {
        "dialogues": 0
    }
    fast = log_row("P1", 0, "training", duration_s=4.0, face_latency_s=0.1)
    fast["seconds"] = {"perception": 1.0, "affect": 0.5, "render": 0.5}
    slow = log_row("P2", 3, "evaluation", duration_s=6.0, face_latency_s=0.3)
    slow["seconds"] = dict.fromkeys(STAGES, 1.0)
    skipped = log_row("P2", 4, "evaluation", status="skipped", duration_s=100.0)
    t = timing_summary({"P1": [fast], "P2": [slow, skipped]})
    assert t["dialogues"] == 2 and t["dialogue_seconds"] == 10.0
    assert t["processing_seconds"] == 8.0  # 2 + 6 stages of 1 s
    per = t["seconds_per_dialogue_second"]
    assert per == {
        "perception": 0.2,
        "affect": 0.15,
        "actor": 0.1,
        "render": 0.15,
        "reward": 0.1,
        "learn": 0.1,
        "total": 0.8,
    }
    assert t["realtime_factor"] == 1.25  # 10 s of dialogue in 8 s
    assert t["face_latency_s"] == {"mean": 0.2, "p95": 0.29, "max": 0.3}
    # Figures are rounded: seconds to 0.1 (dialogue) and 0.01 (processing), rates to 1e-4,
    # the realtime factor to 0.01, latencies to 0.1 ms.
    odd = log_row("P1", 0, "training", duration_s=3.14159, face_latency_s=0.123456)
    odd["seconds"] = {"perception": 1 / 3, "affect": 1 / 7}
    t = timing_summary({"P1": [odd]})
    assert (t["dialogue_seconds"], t["processing_seconds"], t["realtime_factor"]) == (
        3.1,
        0.48,
        6.6,
    )
    per = t["seconds_per_dialogue_second"]
    assert (per["perception"], per["affect"], per["total"]) == (0.1061, 0.0455, 0.1516)
    assert t["face_latency_s"] == {"mean": 0.1235, "p95": 0.1235, "max": 0.1235}
    idle = log_row("P1", 1, "training")
    idle["seconds"] = {}
    assert timing_summary({"P1": [idle]})["realtime_factor"] is None


def test_summary_page(tmp_path: Path) -> None:
    rows = _hand_made()
    rows["P2"][4].update(status="skipped", error="corrupt clip c.mp4")
    summary = evaluation_summary(rows)
    plot_appropriateness(rows, tmp_path / APPROPRIATENESS_PNG, summary["overall"]["kappa"])
    for pid in rows:
        (tmp_path / pid).mkdir()
        plot_mood_evolution(rows[pid], tmp_path / pid / MOOD_PNG)
    (tmp_path / "P1" / VIDEO_MP4).write_bytes(b"")  # P2 has no video; no mood grid either
    extra = {"seed": 7, "models": {"actor": "/cache/actor.pt"}, "seconds": {"total": 12.5}}
    page = write_summary_page(tmp_path, rows, summary, extra)
    text = page.read_text()
    targets = re.findall(r"\]\(([^)]+)\)", text)
    assert APPROPRIATENESS_PNG in targets and "P1/mood.png" in targets and "P2/mood.png" in targets
    assert "P1/story.mp4" in targets and "P2/story.mp4" not in targets
    assert MOOD_GRID_PNG not in targets and "not written" in text
    assert all((tmp_path / t).is_file() for t in targets)  # relative links, all resolvable
    assert (
        "models.actor" not in text
        and "| models | actor /cache/actor.pt |" in text
        and "| seed | 7 |" in text
    )
    assert "skipped: corrupt clip c.mp4" in text and "\\|" in text  # pipes escaped in tables
    assert not list(tmp_path.glob(".*tmp"))  # atomic writes leave no temporary files


def test_html_page_escapes_what_people_wrote(tmp_path: Path) -> None:
    """A story's text, a skip's error and a setting reach the page as text, never as HTML;
    every link on it names a file that exists."""
    from nicosim.replay.output.page import write_html_page

    rows = _hand_made()
    rows["P1"][0]["text"] = 'I <script>alert("won")</script> & more'
    rows["P2"][4].update(status="skipped", error="<b>corrupt</b> clip")
    summary = evaluation_summary(rows)
    (tmp_path / "P1" / "faces").mkdir(parents=True)
    (tmp_path / "P1" / "faces" / "000.png").write_bytes(b"")
    settings = [("story", "<i>mine</i>.toml"), ("seed", 7)]
    text = write_html_page(tmp_path, rows, summary, settings, {"note": "<none> yet"}).read_text()
    assert "<script>" not in text and "&lt;script&gt;alert(" in text
    assert "(skipped: &lt;b&gt;corrupt&lt;/b&gt; clip)" in text
    assert "&lt;i&gt;mine&lt;/i&gt;.toml" in text and "&lt;none&gt; yet" in text
    assert '<img class="face" src="P1/faces/000.png"' in text  # the one face written
    links = re.findall(r'(?:href|src)="([^"#]+)"', text)
    assert links and all((tmp_path / link).is_file() for link in links)


@pytest.mark.parametrize("participants", [1, 2, 4])
def test_the_mood_legends_lie_inside_their_figures(participants: int) -> None:
    """Issue 25: with one participant, moods.png's legend (five emotions in a row) was wider
    than the figure and cut at both sides."""
    from nicosim.replay.output.figures import _pyplot, mood_evolution_figure, mood_grid_figure

    rows = {f"P{k}": log_story(f"P{k}") for k in range(1, participants + 1)}
    for fig in (mood_grid_figure(rows), mood_evolution_figure(rows["P1"])):
        renderer = fig.canvas.get_renderer()
        legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
        assert legends
        for legend in legends:
            box, page = legend.get_window_extent(renderer), fig.bbox
            assert page.x0 <= box.x0 and box.x1 <= page.x1, (box, page)
            assert page.y0 <= box.y0 and box.y1 <= page.y1, (box, page)
        _pyplot().close(fig)


def test_what_was_run_names_each_setting_by_its_option_with_its_value(tmp_path: Path) -> None:
    """Issue 25: the table's labels were the options' help cut at the first " (": it read
    "--vision (the perception's vision channel: paper) | fer2013"."""
    from nicosim.cache.models import ModelsConfig
    from nicosim.replay.config import OPTIONS, ReplayConfig
    from nicosim.replay.output.page import write_html_page
    from nicosim.replay.output.report import settings_of

    config = ReplayConfig(participants=1, models=ModelsConfig(vision="paper"))
    settings = settings_of(config)
    assert list(settings) == [o.option for o in OPTIONS]
    assert settings["--vision"] == "paper" and settings["--participants"] == 1
    rows = {"P1": _hand_made()["P1"]}
    text = write_html_page(tmp_path, rows, evaluation_summary(rows), list(settings.items()))
    assert "<td>--vision</td><td>paper</td>" in text.read_text()
    assert "vision channel:" not in text.read_text()
    assert "1 participant told NICO" in text.read_text()  # not "1 participants"
    md = write_summary_page(tmp_path, rows, evaluation_summary(rows), settings).read_text()
    assert "| --vision | paper |" in md and "1 synthetic participant told" in md


def test_counts_read_as_english() -> None:
    from nicosim.words import counted

    assert counted(1, "participant") == "1 participant"
    assert counted("1", "seed") == "1 seed"
    assert counted(0, "seed") == "0 seeds" and counted(12, "participant") == "12 participants"
    assert counted(2, "process") == "2 processes" and counted(2, "person") == "2 people"


def test_the_pages_say_what_appropriate_means_with_the_preset_faces(tmp_path: Path) -> None:
    """Issue 25: the oracle's empathy table was only in summary.json."""
    from affect.expression.appropriateness import AppropriatenessOracle
    from nicosim.replay.output.page import write_html_page

    oracle = AppropriatenessOracle().to_json()
    rows = _hand_made()
    summary = evaluation_summary(rows)
    text = write_html_page(tmp_path, rows, summary, [("seed", 7)], None, oracle).read_text()
    assert 'What "appropriate" means' in text and 'href="#appropriate"' in text
    assert (
        "When the person shows anger, NICO&#39;s face is appropriate if it shows sadness or "
        "neutral; anger, happiness or surprise is rated no." in text
    )
    for emotion in EMOTIONS:  # the preset faces, beside the page
        assert f'<img class="face" src="presets/{emotion}.png"' in text
        assert (tmp_path / "presets" / f"{emotion}.png").read_bytes().startswith(PNG_MAGIC)
    assert "<td>anger</td><td>no (0)</td><td>no (0)</td><td>yes (1)</td>" in text
    links = re.findall(r'(?:href|src)="([^"#]+)"', text)
    assert all((tmp_path / link).is_file() for link in links)
    assert "concern (sadness) or calm (neutral)" in text  # the built-in table, explained
    mirror = AppropriatenessOracle({e: {e: 1.0} for e in EMOTIONS}).to_json()
    own = write_html_page(tmp_path, rows, summary, [], None, mirror).read_text()
    assert "concern" not in own and "the table this run was given" in own
    assert "When the person shows anger, NICO&#39;s face is appropriate if it shows anger;" in own
    md = write_summary_page(tmp_path, rows, summary, {}, None, oracle).read_text()
    assert "- When the person shows sadness, NICO's face is appropriate if it shows sadness" in md
