"""``nicosim annotate`` on a real tiny replay: the study, the server's API and its refusals,
the export, the results, and load and SIGKILL tests against the real server on loopback."""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path

import av
import numpy as np
import pytest

from benchmarks.loadgen import run_raters
from nicosim.cli import main
from nicosim.replay.output.summary import stored_figures
from nicosim.web.study import EXPORT_FIELDS, Study
from tests.support import annotate_server, request

pytestmark = pytest.mark.slow

GOOD = {"position": 1, "response": "appropriate", "emotion": "sadness", "rt_ms": 1500}


def _count(out: Path) -> int:
    with sqlite3.connect(out / "study" / "study.sqlite") as conn:
        return int(conn.execute("SELECT COUNT(*) FROM ratings").fetchone()[0])


def test_the_study_shows_every_evaluation_interaction_blind(tiny_study: Path) -> None:
    study = Study.open(tiny_study)
    trials = sorted(study.trials.values(), key=lambda t: t.id)
    inter = [t for t in trials if t.kind == "interaction"]
    checks = [t for t in trials if t.kind == "attention"]
    # 2 participants x 2 evaluation dialogues x 2 actors, and 2 attention checks.
    assert len(inter) == 8 and len(checks) == 2
    assert {t.info["actor"] for t in inter} == {"online", "pretrained"}
    log = [json.loads(x) for x in (tiny_study / "P1" / "log.jsonl").read_text().splitlines()]
    first = next(r for r in log if r["phase"] == "evaluation")
    t = next(t for t in inter if t.stimulus == "P1-e01-online")
    assert (t.info["intended"], t.info["expressed"]) == (first["portrayed"], first["expressed"])
    frames = {}
    for actor in ("online", "pretrained"):
        with av.open(str(study.folder / "stimuli" / f"P1-e01-{actor}.mp4")) as c:
            assert c.streams.audio[0].codec_context.name == "aac"  # the participant's voice
            frames[actor] = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    clip_frames = 125  # a 5 s dialogue at 25 fps, then 0.4 s of easing and 2 s held
    assert len(frames["online"]) == len(frames["pretrained"]) == clip_frames + 60
    # Nothing tells the actors apart until NICO responds (the same clip, a neutral face).
    for k in (0, clip_frames - 1):
        diff = np.abs(frames["online"][k].astype(int) - frames["pretrained"][k].astype(int))
        assert diff.mean() < 1.0
    end = np.abs(frames["online"][-1].astype(int) - frames["pretrained"][-1].astype(int))
    assert end[:, 400:].mean() > end[:, :400].mean()  # the faces differ, the clips do not
    for c in checks:
        assert c.info["instructed"]["response"] in ("appropriate", "inappropriate")
    assert study.folder.stat().st_mode & 0o077 == 0  # the study is its owner's
    assert (study.folder / "admin.txt").stat().st_mode & 0o077 == 0
    study.close()


def test_the_server_serves_each_annotator_their_own_trials_and_refuses_the_rest(
    tiny_study: Path,
) -> None:
    with annotate_server(tiny_study, "--invite", "2") as s:
        a1, a2 = s.links["A01"], s.links["A02"]
        study = Study.open(tiny_study)
        order = {a.label: study.order(a) for a in study.store.annotators()}
        admin_token = study.admin_token()
        study.close()
        assert (tiny_study / "study" / "invites.txt").read_text().split() == ["A01", a1, "A02", a2]
        db = (tiny_study / "study" / "study.sqlite").read_bytes()
        assert a1.encode() not in db and admin_token.encode() not in db  # only hashes

        status, headers, body = request(s.base, "GET", f"/a/{a1}/state")
        assert status == 200 and json.loads(body) == {
            "label": "A01",
            "total": 10,
            "done": 0,
            "trial": {"position": 1, "instruction": order["A01"][0].info.get("instruction")},
        }
        assert headers["content-security-policy"].startswith("default-src 'self'")
        assert headers["referrer-policy"] == "no-referrer"
        for label, token in (("A01", a1), ("A02", a2)):  # by position, in their own order
            for n in (1, 5):
                status, headers, video = request(s.base, "GET", f"/a/{token}/media/{n}")
                expected = (tiny_study / "study" / order[label][n - 1].file).read_bytes()
                assert status == 200 and video == expected
        unknown = ["/a/" + "x" * 22 + "/state", "/a/../admin/state", f"/a/{a1}x/state"]
        unknown += [f"/a/{a1}/media/{n}" for n in (0, 11, -1)]
        unknown += [f"/admin/{a1}/", f"/admin/{a1}/export.csv", "/admin/x/export.csv"]
        for path in unknown:
            assert request(s.base, "GET", path)[0] == 404, path

        url = f"/a/{a1}/rating"
        for body_, headers_, want in (
            (json.dumps(GOOD), {"Content-Type": "text/plain"}, 415),
            (json.dumps(GOOD | {"pad": "x" * 3000}), {"Content-Type": "application/json"}, 413),
            ("{not json", {"Content-Type": "application/json"}, 400),
            ("[1, 2]", {"Content-Type": "application/json"}, 400),
            ("\xff\xfe", {"Content-Type": "application/json"}, 400),
        ):
            assert request(s.base, "POST", url, body_, headers_)[0] == want
        for bad in (
            {k: v for k, v in GOOD.items() if k != "emotion"},
            GOOD | {"extra": 1},
            GOOD | {"position": 0},
            GOOD | {"position": 11},
            GOOD | {"position": "1"},
            GOOD | {"position": True},
            GOOD | {"response": "maybe"},
            GOOD | {"emotion": "joy"},
            GOOD | {"rt_ms": -1},
            GOOD | {"rt_ms": 10**9},
            GOOD | {"rt_ms": 1.5},
        ):
            status, _, answer = request(s.base, "POST", url, bad)
            assert status == 422, (bad, answer)
        assert request(s.base, "POST", "/a/" + "y" * 22 + "/rating", GOOD)[0] == 404
        assert request(s.base, "GET", url)[0] == 405
        assert _count(tiny_study) == 0  # nothing bad changed anything

        status, _, answer = request(s.base, "POST", url, GOOD)
        assert status == 200 and json.loads(answer)["outcome"] == "stored"
        assert json.loads(answer)["done"] == 1 and json.loads(answer)["trial"]["position"] == 2
        status, _, answer = request(s.base, "POST", url, GOOD | {"rt_ms": 99})  # resent
        assert status == 200 and json.loads(answer)["outcome"] == "duplicate"
        assert request(s.base, "POST", url, GOOD | {"response": "inappropriate"})[0] == 409
        assert _count(tiny_study) == 1

        admin = s.admin.removeprefix(s.base)
        assert admin == f"/admin/{admin_token}/"
        status, headers, csv = request(s.base, "GET", admin + "export.csv")
        assert status == 200 and headers["content-type"].startswith("text/csv")
        header, row = csv.decode().splitlines()
        assert header.split(",") == list(EXPORT_FIELDS)
        assert row.startswith(f"A01,1,{order['A01'][0].stimulus},")
        status, _, jsonl = request(s.base, "GET", admin + "export.jsonl")
        assert json.loads(jsonl)["response_time_ms"] == 1500
        assert request(s.base, "GET", admin)[0] == 200
        assert request(s.base, "GET", admin + "out/summary.json")[0] == 200
        for path, want in (
            ("out/../../../etc/passwd", 400),
            ("out/P1/../../study/admin.txt", 400),
            ("out/P1%2Flog.jsonl", 400),
            ("out/%2e%2e/x.json", 400),
            ("out//etc/passwd", 400),
            ("out/study/study.sqlite", 404),
            ("out/study/admin.txt", 404),
            ("out/study/invites.txt", 404),
            ("out/nothing.html", 404),
        ):
            assert request(s.base, "GET", admin + path)[0] == want, path
        stimulus = admin + "out/study/" + order["A01"][0].file
        assert request(s.base, "GET", stimulus)[0] == 200
        status, _, body = request(s.base, "GET", "/", headers={"Host": "rebound.example"})
        assert status == 400


def test_annotate_refuses_what_it_cannot_do(
    tiny_study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nicosim.web.serve import exposure_warning

    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["annotate", str(empty), "--no-serve"]) == 2
    assert "no finished replay here (summary.json is missing)" in capsys.readouterr().err
    assert not (empty / "study").exists()
    assert main(["annotate", str(tiny_study), "--report"]) == 0
    assert "no real ratings yet" in capsys.readouterr().err
    web = ["replay", "--out", str(tmp_path / "web"), "--reward", "web", "--participants", "2"]
    assert main(web) == 2
    assert "--reward web: one participant rates in the browser" in capsys.readouterr().err
    assert main(["annotate", str(tiny_study), "--invite", "-1", "--no-serve"]) == 2
    assert main(["annotate", str(tiny_study), "--export", str(tmp_path / "r.txt")]) == 2
    assert "expected a .csv or .jsonl file name" in capsys.readouterr().err
    assert main(["annotate", str(tiny_study), "--export", str(tmp_path / "r.csv")]) == 0
    assert (tmp_path / "r.csv").read_text().strip() == ",".join(EXPORT_FIELDS)
    assert main(["annotate", str(tiny_study), "--port", "70000"]) == 2
    assert "--port: expected 0 to 65535" in capsys.readouterr().err
    with annotate_server(tiny_study) as s:  # the port is taken
        assert main(["annotate", str(tiny_study), "--port", str(s.port)]) == 2
        assert "cannot listen there" in capsys.readouterr().err
    warning = exposure_warning("0.0.0.0")
    assert warning is not None and "every machine that can reach this one" in warning
    assert exposure_warning("127.0.0.1") is None and exposure_warning("localhost") is None
    # A replay resumed or redone after the study was made: the study is not silently stale.
    log = tiny_study / "P1" / "log.jsonl"
    log.write_text(log.read_text().replace("I miss my grandmother.", "Changed."))
    assert main(["annotate", str(tiny_study), "--no-serve"]) == 2
    assert "was made from another replay" in capsys.readouterr().err


def test_fifty_concurrent_annotators_each_rating_is_stored_exactly_once(
    tiny_study: Path,
) -> None:
    study = Study.open(tiny_study)
    tokens = [t for _, t in study.invite(50)]
    study.close()
    with annotate_server(tiny_study) as s:
        first = run_raters(s.base, tokens, raters=50, seconds=120)
        assert first.statuses == {"200 stored": 500}, first.statuses
        again = run_raters(s.base, tokens, raters=50, seconds=120)  # every rating sent again
        assert again.statuses == {"200 duplicate": 500}, again.statuses
    assert _count(tiny_study) == 500
    _check_acked(tiny_study, first.acked)
    # The server, stopped, rewrote the replay's summary with the real ratings.
    summary = json.loads((tiny_study / "summary.json").read_text())
    assert summary["real_annotators"]["annotators"]["invited"] == 50


def _check_acked(out: Path, acked: list) -> None:
    """Every acknowledged rating is in the database, with the answers acknowledged."""
    study = Study.open(out)
    by_hash = {a.token_hash: a for a in study.store.annotators()}
    from nicosim.web.tokens import token_hash

    stored = {(r.annotator, r.position): r for r in study.store.ratings()}
    for a in acked:
        r = stored[(by_hash[token_hash(a.token)].id, a.position)]
        assert (r.response, r.emotion) == (a.response, a.emotion)
    study.close()


def test_a_server_killed_mid_load_keeps_every_acknowledged_rating(tiny_study: Path) -> None:
    study = Study.open(tiny_study)
    tokens = [t for _, t in study.invite(150)]  # 1500 ratings to give
    study.close()
    with annotate_server(tiny_study) as s:
        killed = threading.Event()

        def kill_at_300() -> None:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and _count(tiny_study) < 300:
                time.sleep(0.005)
            s.kill()  # SIGKILL in the middle of the load
            killed.set()

        threading.Thread(target=kill_at_300, daemon=True).start()
        during = run_raters(s.base, tokens, raters=50, seconds=60)
        assert killed.wait(10)
    assert during.statuses.get("error", 0) > 0  # the kill cut requests off
    # Stored before the kill: every acknowledged rating, and perhaps some whose answer the
    # kill cut off (committed, not yet acknowledged: the page would send them again).
    assert 0 < len(during.acked) <= _count(tiny_study) < 1500
    _check_acked(tiny_study, during.acked)
    with annotate_server(tiny_study) as s:  # restarted: the rest is given, the acked resent
        after = run_raters(s.base, tokens, raters=50, seconds=120)
    assert set(after.statuses) <= {"200 stored", "200 duplicate"}, after.statuses
    assert after.statuses["200 duplicate"] >= len(during.acked)
    assert _count(tiny_study) == 1500
    _check_acked(tiny_study, during.acked + after.acked)


def test_results_from_real_ratings_follow_the_exclusion_rule(tiny_study: Path) -> None:
    import asyncio

    from nicosim.replay.output.summary import cohen_kappa
    from nicosim.web.results import fleiss_kappa, real_ratings
    from nicosim.web.store import RatingWriter, Submission

    study = Study.open(tiny_study)
    a1, a2, a3, a4 = (a for a, _ in study.invite(4))

    def answer(label: str, trial: object) -> tuple[str, str]:
        info = trial.info  # type: ignore[attr-defined]
        if trial.kind == "attention":  # type: ignore[attr-defined]
            want = info["instructed"]
            wrong = "inappropriate" if want["response"] == "appropriate" else "appropriate"
            failed = label == "A03" and trial.stimulus == "check-1"  # type: ignore[attr-defined]
            return (wrong if failed else want["response"]), want["emotion"]
        online = info["actor"] == "online"
        if label == "A01":  # the online faces are appropriate; reads every emotion right
            return ("appropriate" if online else "inappropriate"), info["intended"]
        return "appropriate", info["intended"] if online else "neutral"

    jobs = []
    for a in (a1, a2, a3, a4):
        for position, trial in enumerate(study.order(a), 1):
            if a is a4 and position > 3:
                break
            response, emotion = answer(a.label, trial)
            jobs.append(Submission(a.id, position, trial.id, response, emotion, 800))
    writer = RatingWriter(study.folder / "study.sqlite")

    async def store_all() -> list[str]:
        return list(await asyncio.gather(*(writer.store(j) for j in jobs)))

    assert set(asyncio.run(store_all())) == {"stored"}
    writer.close()
    real = real_ratings(study)
    assert real["annotators"]["included"] == ["A01", "A02"]
    assert real["annotators"]["excluded"] == {
        "A03": "failed 1 of 2 attention checks",
        "A04": "incomplete: 3 of 10 trials",
    }
    assert real["attention_checks"]["A03"] == {"answered": 2, "failed": 1}
    for p in ("P1", "P2"):  # online faces: both say appropriate; pre-trained: one of two
        assert real["participants"][p]["appropriateness"] == 1.0
        assert real["participants"][p]["baseline_appropriateness"] == 0.5
    o = real["overall"]
    assert o["fleiss_kappa"] == pytest.approx(fleiss_kappa([[2, 0]] * 4 + [[1, 1]] * 4))
    assert o["emotion_agreement_intended"] == 0.75  # A01 8 of 8, A02 4 of 8
    own = []
    for p in ("P1", "P2"):
        rows = [json.loads(x) for x in (tiny_study / p / "log.jsonl").read_text().splitlines()]
        own += [r["participant_rating"] for r in rows if r["phase"] == "evaluation"]
    assert o["kappa"] == cohen_kappa(own, [True] * len(own))  # the mean annotator: all yes
    assert real["trials"]["P1-e01-pretrained"] == {"appropriate": 0.5, "votes": 2}
    study.close()
    # The replay's summary, its pages and Fig. 9 take the real ratings in.
    figure = (tiny_study / "appropriateness.png").read_bytes()
    assert main(["annotate", str(tiny_study), "--report"]) == 0
    summary = json.loads((tiny_study / "summary.json").read_text())
    assert summary["real_annotators"] == stored_figures(json.loads(json.dumps(real)))
    html = (tiny_study / "index.html").read_text()
    assert "Real annotators" in html and "failed 1 of 2 attention checks" in html
    assert "mean real annotator" in (tiny_study / "index.md").read_text()
    assert (tiny_study / "appropriateness.png").read_bytes() != figure
