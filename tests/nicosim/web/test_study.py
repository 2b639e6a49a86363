"""The study's parts without a server: tokens and orders, served paths, the ratings store."""

from __future__ import annotations

import asyncio
import sqlite3
from pathlib import Path

import pytest

from nicosim.web.files import Refused, safe_file
from nicosim.web.results import fleiss_kappa
from nicosim.web.store import RatingWriter, Store, StoreError, Submission, TrialSpec
from nicosim.web.tokens import TOKEN_RE, new_token, same_token, token_hash, trial_order


def test_tokens_are_unguessable_and_only_their_hash_is_kept() -> None:
    tokens = {new_token() for _ in range(200)}
    assert len(tokens) == 200 and all(TOKEN_RE.fullmatch(t) for t in tokens)
    t = next(iter(tokens))
    assert same_token(t, token_hash(t)) and not same_token(t[:-1] + "x", token_hash(t))
    assert not same_token("../../etc/passwd", token_hash(t))


def test_each_annotator_has_their_own_order_with_checks_spread_never_first() -> None:
    interactions, checks = list(range(10, 30)), [1, 2]
    orders = [trial_order(token_hash(new_token()), interactions, checks) for _ in range(50)]
    for order in orders:
        assert sorted(order) == sorted(interactions + checks)
        where = sorted(order.index(c) for c in checks)
        assert where[0] >= 1  # never the first trial
        assert where[0] < 11 <= where[1]  # one check in each half
    assert len({tuple(o) for o in orders}) == 50
    h = token_hash(new_token())
    assert trial_order(h, interactions, checks) == trial_order(h, interactions, checks)
    assert trial_order(h, [5], [1, 2])[0] == 5  # tiny studies too


def test_only_the_folders_own_files_are_served(tmp_path: Path) -> None:
    root = tmp_path / "out"
    (root / "P1").mkdir(parents=True)
    (root / "index.html").write_text("<p>hi</p>")
    (root / "P1" / "log.jsonl").write_text("{}\n")
    (root / "secret.sqlite").write_text("db")
    (root / ".hidden.html").write_text("x")
    (tmp_path / "outside.html").write_text("x")
    (root / "link.html").symlink_to(tmp_path / "outside.html")
    (root / "P1" / "inside.html").symlink_to(root / "index.html")
    assert safe_file(root, "index.html") == (root / "index.html").resolve()
    assert safe_file(root, "P1/log.jsonl").name == "log.jsonl"
    assert safe_file(root, "P1/inside.html").name == "index.html"  # a link inside stays inside
    for path, raw, status in (
        ("../outside.html", b"", 400),
        ("P1/../../outside.html", b"", 400),
        ("/etc/passwd", b"", 400),
        (str(tmp_path / "outside.html"), b"", 400),
        ("P1\\log.jsonl", b"", 400),
        ("P1/log.jsonl", b"/out/P1%2Flog.jsonl", 400),
        ("P1/log.jsonl", b"/out/P1%5clog.jsonl", 400),
        ("..", b"/out/%2e%2e", 400),
        (".hidden.html", b"", 400),
        ("index.html\x00.png", b"", 400),
        ("link.html", b"", 404),  # a symlink out of the folder
        ("secret.sqlite", b"", 404),  # not a served kind
        ("P1", b"", 404),  # a folder
        ("nothing.html", b"", 404),
    ):
        with pytest.raises(Refused) as err:
            safe_file(root, path, raw)
        assert err.value.status == status, path


def _store(tmp_path: Path) -> Store:
    specs = [TrialSpec(f"s{k}", "interaction", f"stimuli/s{k}.mp4", {"k": k}) for k in range(3)]
    store = Store.create(tmp_path / "study.sqlite", {"config": "{}", "admin": "x"}, specs)
    store.add_annotators([token_hash(new_token()), token_hash(new_token())])
    return store


def test_a_rating_is_stored_once_and_the_first_answers_are_kept(tmp_path: Path) -> None:
    store = _store(tmp_path)
    writer = RatingWriter(store.path)

    async def submit_all() -> list[str]:
        first = Submission(1, 1, 1, "appropriate", "anger", 900)
        again = Submission(1, 1, 1, "appropriate", "anger", 1200)  # same answers, resent
        other = Submission(1, 1, 1, "inappropriate", "anger", 900)  # other answers
        same_trial = Submission(1, 2, 1, "appropriate", "anger", 900)  # trial 1 at position 2
        second = Submission(2, 1, 2, "inappropriate", "neutral", 0)
        missing = Submission(9, 1, 1, "appropriate", "anger", 1)  # no such annotator
        jobs = [first, again, other, same_trial, second, missing]
        return list(await asyncio.gather(*(writer.store(s) for s in jobs)))

    outcomes = asyncio.run(submit_all())
    writer.close()
    assert outcomes == ["stored", "duplicate", "conflict", "conflict", "stored", "failed"]
    rows = store.ratings()
    assert [(r.annotator, r.position, r.response, r.rt_ms) for r in rows] == [
        (1, 1, "appropriate", 900),
        (2, 1, "inappropriate", 0),
    ]
    assert rows[0].received.endswith("+00:00")


def test_the_database_is_in_wal_mode_and_versioned(tmp_path: Path) -> None:
    store = _store(tmp_path)
    assert store.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert store.conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    store.conn.execute("PRAGMA user_version = 7")
    store.close()
    with pytest.raises(StoreError, match="schema version 7, this nicosim reads version 1"):
        Store(tmp_path / "study.sqlite")
    (tmp_path / "junk.sqlite").write_bytes(b"not a database" * 100)
    with pytest.raises(StoreError, match=r"junk\.sqlite: not a study database"):
        Store(tmp_path / "junk.sqlite")
    other = sqlite3.connect(tmp_path / "other.sqlite")
    other.execute("CREATE TABLE meta (key TEXT, value TEXT)")
    other.commit()
    other.close()
    with pytest.raises(StoreError, match=r"other\.sqlite: not a study database"):
        Store(tmp_path / "other.sqlite")
    with pytest.raises(StoreError, match="no study database here"):
        Store(tmp_path / "none.sqlite")
    assert not (tmp_path / "none.sqlite").exists()


def test_fleiss_kappa_matches_the_textbook_example() -> None:
    # Fleiss (1971) as worked on Wikipedia: 10 items, 14 raters, 5 categories: kappa 0.210.
    counts = [
        [0, 0, 0, 0, 14],
        [0, 2, 6, 4, 2],
        [0, 0, 3, 5, 6],
        [0, 3, 9, 2, 0],
        [2, 2, 8, 1, 1],
        [7, 7, 0, 0, 0],
        [3, 2, 6, 3, 0],
        [2, 5, 3, 2, 2],
        [6, 5, 2, 1, 0],
        [0, 2, 2, 3, 7],
    ]
    assert fleiss_kappa(counts) == pytest.approx(0.2099, abs=1e-4)
    assert fleiss_kappa([[3, 0], [0, 3]]) == pytest.approx(1.0)
    assert fleiss_kappa([[3, 0], [3, 0]]) is None  # all in one category: undefined
    assert fleiss_kappa([[1, 0]]) is None  # one rater
    with pytest.raises(ValueError, match="same number of raters"):
        fleiss_kappa([[2, 1], [1, 1]])


def test_videos_for_web_pages_have_their_index_first(tmp_path: Path) -> None:
    import numpy as np

    from affect.media import read_audio, read_frames, write_mp4

    frames = [np.full((48, 64, 3), 20 * k, np.uint8) for k in range(10)]
    sound = np.sin(np.arange(8000) / 10.0).astype(np.float32) * 0.5
    plain = write_mp4(tmp_path / "plain.mp4", frames, 25, sound, 16000)
    fast = write_mp4(tmp_path / "fast.mp4", frames, 25, sound, 16000, faststart=True)
    head = fast.read_bytes()
    assert head.index(b"moov") < head.index(b"mdat")  # a browser needs no second request
    assert plain.read_bytes().index(b"moov") > plain.read_bytes().index(b"mdat")
    for a, b in zip(read_frames(plain)[0], read_frames(fast)[0], strict=True):
        np.testing.assert_array_equal(a, b)  # the same stream, only moved
    np.testing.assert_array_equal(read_audio(plain), read_audio(fast))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.mp4", "plain.mp4"]
