"""Real people's pages in a real browser (Debian's Chromium, headless, through Playwright): an
annotator's session with an attention check and a resume, and a participant rating a tiny
replay through ``nicosim replay --reward web``, the browser closed and the server killed on
the way. A failing page leaves its screenshot in ``test-artifacts/``."""

from __future__ import annotations

import json
import re
import signal
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from nicosim.web.study import Study
from tests.support import (
    annotate_server,
    chromium,
    screenshot_on_failure,
    start_participant_page,
    tiny_args,
)

pytestmark = pytest.mark.slow

LABELS = {"appropriate": "appropriate", "not appropriate": "inappropriate"}


def _rate_one(page: Any, k: int) -> bool:
    """Watch the trial's recording and answer it (as instructed on a check); True on a check."""
    page.wait_for_selector("#q-response:not([disabled])", timeout=30000)
    instruction = page.text_content("#instruction") if page.is_visible("#instruction") else ""
    if m := re.search(r'answer "([a-z ]+)" and "([a-z]+)"', instruction or ""):
        response, emotion = LABELS[m[1]], m[2]
    else:
        response, emotion = ("appropriate", "inappropriate")[k % 2], "sadness"
    page.check(f"input[name=response][value={response}]")
    page.check(f"input[name=emotion][value={emotion}]")
    page.click("#submit")
    page.wait_for_selector(f"#progress[value='{k + 1}']", timeout=30000)
    return bool(m)


def _fast(page: Any) -> None:
    """Recordings at 16 times their speed (a person watches them at 1x)."""
    page.evaluate(
        "() => { const v = document.getElementById('video');"
        " v.defaultPlaybackRate = 16; v.playbackRate = 16; }"
    )


def test_an_annotator_rates_every_trial_with_checks_and_resumes(tiny_study: Path) -> None:
    with annotate_server(tiny_study, "--invite", "1") as server, chromium() as browser:
        url = f"{server.base}/a/{server.links['A01']}"
        page = browser.new_page()
        with screenshot_on_failure(page, "annotator"):
            started = time.perf_counter()
            page.goto(url)
            page.wait_for_selector("body[data-ready=intro]")
            assert page.is_visible("#start") and page.text_content("#progress-text") == (
                "0 of 10 rated"
            )
            _fast(page)
            page.click("#start")
            done, checks = 0, 0
            while checks == 0 or done < 2:  # leave after an attention check
                checks += _rate_one(page, done)
                done += 1
            page.close()  # the browser closed mid-study
            page = browser.new_page()
            page.goto(url)
            page.wait_for_selector("body[data-ready=trial]")  # straight back to the next trial
            assert page.is_visible("#welcome-back")
            assert page.text_content("#progress-text") == f"{done} of 10 rated"
            _fast(page)
            page.click("#play")
            while done < 10:
                checks += _rate_one(page, done)
                done += 1
            page.wait_for_selector("body[data-ready=done]")
            assert page.is_visible("#done") and checks == 2
        seconds = time.perf_counter() - started
    study = Study.open(tiny_study)
    from nicosim.web.results import annotator_status

    (status,) = annotator_status(study)
    assert (status.done, status.checks_done, status.checks_failed) == (10, 2, 0)
    assert status.exclusion is None
    rows = study.export_rows()
    assert [r["trial"] for r in rows] == list(range(1, 11))
    assert all(0 <= r["response_time_ms"] < seconds * 1000 for r in rows)
    study.close()


def _answer(page: Any, answers: list[str], done: int) -> int:
    for a in answers:
        page.wait_for_selector("body[data-ready=question]", timeout=60000)
        page.wait_for_selector(f"#{a}:not([disabled])", timeout=30000)  # the video played
        page.click(f"#{a}")
        done += 1
        page.wait_for_selector(f"#progress[value='{done}']", timeout=30000)
    return done


def test_a_participant_rates_a_tiny_replay_in_the_browser(
    tiny_replay: Path, tmp_path: Path
) -> None:
    out = tmp_path / "web"
    cache = tiny_replay.parent / "cache"  # the tiny models and the participants' recordings
    cmd = [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out), "--reward", "web"]
    cmd += ["--port", "0", "--no-video", *tiny_args(tmp_path, cache), "--participants", "1"]
    given = ["yes", "no", "skip", "yes", "no", "yes", "yes", "no"]  # 4 training, 2 x 2 blind
    with chromium() as browser:
        proc, url = start_participant_page(cmd)
        page = browser.new_page()
        try:
            with screenshot_on_failure(page, "participant"):
                page.goto(url)
                page.wait_for_selector("body[data-ready=waiting]")
                done = _answer(page, given[:2], 0)
                page.close()  # the browser closed, then back
                page = browser.new_page()
                page.goto(url)
                done = _answer(page, given[2:5], done)
                proc.send_signal(signal.SIGKILL)  # the replay and its server, mid-story
                proc.wait(10)
                journal = json.loads((out / "P1" / "ratings.json").read_text())
                assert len(journal) == 5
                proc, again = start_participant_page([*cmd, "--resume"])
                assert again.rsplit("/", 1)[1] == url.rsplit("/", 1)[1]  # the same link's token
                page.goto(again)
                page.wait_for_selector("body[data-ready=question]", timeout=60000)
                assert page.text_content("#progress-text") == "5 of 8 rated"
                assert "face 2 of 2" in (page.text_content("#q-header") or "")  # not face 1
                _answer(page, given[5:], done)
                page.wait_for_selector("body[data-ready=done]", timeout=120000)
                assert page.is_visible("#summary")
                page.click("#summary-link")
                page.wait_for_load_state()
                assert page.title() == "NICO story replay"  # OUT/index.html, served
                assert page.locator("img.face").count() >= 8
        finally:
            proc.send_signal(signal.SIGINT)  # Ctrl-C ends the serving of the summary
            code = proc.wait(30)
    assert code == 0
    rows = [json.loads(x) for x in (out / "P1" / "log.jsonl").read_text().splitlines()]
    assert [r["participant_answer"] for r in rows[:4]] == given[:4]
    assert [r["reward"] for r in rows[:4]] == [1.0, 0.0, None, 1.0]
    journal = json.loads((out / "P1" / "ratings.json").read_text())
    assert sorted(journal) == ["0", "1", "2", "3", "4", "4-baseline", "5", "5-baseline"]
    for r, pair in zip(rows[4:], (given[4:6], given[6:8]), strict=True):  # blind, keyed order
        first = (out / "P1" / "blind" / f"{r['step'] + 1:02d}-face1.png").read_bytes()
        nico_first = first == (out / "P1" / r["face"]).read_bytes()
        nico, base = pair if nico_first else pair[::-1]
        assert (r["participant_answer"], r["baseline"]["participant_answer"]) == (nico, base)
    assert "index.html" in {p.name for p in out.iterdir()}
