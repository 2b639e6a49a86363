"""affect.io.atomic_write, the project's one atomic writer: file mode, and a failed write."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from affect.errors import UnwritablePath
from affect.io import atomic_write, save_npz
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
