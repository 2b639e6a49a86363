"""affect.io: the one atomic writer (mode, failed writes), npz and JSON files, their errors."""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from affect import io as affect_io
from affect.errors import UnwritablePath
from affect.io import SaveFileError, atomic_write, load_npz, read_json, save_npz, write_json
from nicosim.render import write_png


@pytest.fixture
def umask() -> Iterator[None]:
    """Restore the process's umask after a test that sets it."""
    old = os.umask(0o022)
    os.umask(old)
    yield
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize(("mask", "expected"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_file_has_the_mode_the_umask_gives(
    tmp_path: Path, umask: None, mask: int, expected: int
) -> None:
    os.umask(mask)
    with atomic_write(tmp_path / "r.json", "w") as fh:
        fh.write("{}")
    save_npz(tmp_path / "s.npz", "test", 1, {"x": np.zeros(2)})
    write_png(tmp_path / "p.png", np.zeros((4, 4, 3), np.uint8))
    # The same mode as a file written with a plain open() under this umask.
    (tmp_path / "plain").write_text("x")
    assert _mode(tmp_path / "plain") == expected
    for name in ("r.json", "s.npz", "p.png"):
        assert _mode(tmp_path / name) == expected, name


def test_failed_write_keeps_the_older_file(tmp_path: Path) -> None:
    target = tmp_path / "results.json"
    target.write_text("the older results")
    with pytest.raises(RuntimeError, match="killed"), atomic_write(target, "w") as fh:
        fh.write("half of the new")
        raise RuntimeError("killed mid-write")
    assert target.read_text() == "the older results"
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]  # no temporary left


def test_a_folder_or_a_missing_folder_is_named(tmp_path: Path) -> None:
    with pytest.raises(UnwritablePath, match="it is a folder"), atomic_write(tmp_path):
        pass
    missing = tmp_path / "no" / "x.bin"
    with pytest.raises(UnwritablePath, match=r"folder .*no does not exist"), atomic_write(missing):
        pass


def test_umask_is_read_without_changing_it(monkeypatch: pytest.MonkeyPatch, umask: None) -> None:
    os.umask(0o027)
    # Linux says it in /proc: the mask is not set, even for a moment (other threads write).
    calls: list[int] = []
    real_umask = os.umask
    monkeypatch.setattr(os, "umask", lambda m: calls.append(m) or real_umask(m))
    assert affect_io._umask() == 0o027 and calls == []
    # Elsewhere (no /proc): set and restored.
    real_read = Path.read_text

    def no_proc(self: Path, *args: object, **kwargs: object) -> str:
        if str(self).startswith("/proc"):
            raise FileNotFoundError(self)
        return real_read(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Path, "read_text", no_proc)
    assert affect_io._umask() == 0o027
    assert len(calls) == 2 and real_umask(0o027) == 0o027  # restored


def test_npz_round_trip_and_every_bad_file(tmp_path: Path) -> None:
    path = tmp_path / "a.npz"
    arrays = {"w": np.arange(6, dtype=np.float32).reshape(2, 3), "n": np.array(7)}
    save_npz(path, "test.fmt", 3, arrays)
    with np.load(path, allow_pickle=False) as z:  # the tags are in the file itself
        assert str(z["__format__"]) == "test.fmt" and int(z["__version__"]) == 3
        assert z["__version__"].dtype == np.int64
    got = load_npz(path, "test.fmt", 3)
    assert sorted(got) == ["n", "w"]
    np.testing.assert_array_equal(got["w"], arrays["w"])
    assert got["w"].dtype == np.float32 and got["n"] == 7

    def error(p: Path, fmt: str = "test.fmt", version: int = 3) -> str:
        with pytest.raises(SaveFileError) as exc:
            load_npz(p, fmt, version)
        return str(exc.value)

    assert error(tmp_path / "none.npz") == f"{tmp_path / 'none.npz'}: no such file"
    assert error(path, fmt="other") == f"{path}: expected a other file, found format 'test.fmt'"
    assert error(path, version=4) == f"{path}: test.fmt version 3, this code reads version 4"
    untagged = tmp_path / "untagged.npz"
    np.savez(untagged, w=np.zeros(2))
    assert error(untagged) == f"{untagged}: expected a test.fmt file, found format 'none'"
    no_version = tmp_path / "no_version.npz"
    np.savez(no_version, __format__=np.array("test.fmt"))
    assert error(no_version) == f"{no_version}: test.fmt version -1, this code reads version 3"
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:100])
    assert error(truncated).startswith(f"{truncated}: corrupt, or not a test.fmt file (")
    # Loading never unpickles: an archive holding a pickled object is refused, not run.
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, __format__="test.fmt", __version__=3, x=np.array([{"a": 1}], dtype=object))
    assert "it holds pickled objects); nicosim never unpickles" in error(pickled)
    assert "allow_pickle" not in error(pickled)
    folder = tmp_path / "folder.npz"
    folder.mkdir()
    assert error(folder) == f"{folder}: no such file"
    with pytest.raises(TypeError, match=r"^array 'x' has dtype object, which cannot be saved"):
        save_npz(tmp_path / "o.npz", "test.fmt", 1, {"x": np.array([None, 1], dtype=object)})
    assert not (tmp_path / "o.npz").exists()


def test_json_round_trip_and_bad_files(tmp_path: Path) -> None:
    path = tmp_path / "r.json"
    doc = {"b": [1, 2.5, None], "a": {"x": "é"}}
    write_json(path, doc)
    text = path.read_text()
    assert text == json.dumps(doc, indent=2) + "\n"  # indented, keys in order, a last newline
    assert read_json(path) == doc
    with pytest.raises(SaveFileError, match=r"^\S*none\.json: no such file$"):
        read_json(tmp_path / "none.json")
    path.write_text("{")
    with pytest.raises(SaveFileError, match=r"^\S*r\.json: not valid JSON \("):
        read_json(path)
    path.write_bytes(b"\xff\xfe{}")
    with pytest.raises(SaveFileError, match=r"^\S*r\.json: not valid JSON \("):
        read_json(path)
