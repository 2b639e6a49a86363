"""Saving and loading GWR networks: an atomic, versioned ``.npz`` of plain arrays, no pickle.

The archive (format ``nicosim.gwr``, version 1) holds ``config`` (JSON of the
:class:`~affect.gwr.config.GWRConfig`), ``dim``, ``weights`` ``(n, dim)``, ``firing`` ``(n,)``,
``wins`` ``(n,)``, ``edges`` ``(E, 2)`` with ``i < j``, their ``ages`` ``(E,)``, ``histograms``
``(n, num_labels)`` and ``rng`` (JSON of the PCG64 state). Loading checks every array, so a
truncated, corrupt or inconsistent file is a :class:`~affect.io.SaveFileError`, never a silently
wrong network.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, fields
from typing import Any, Self

import numpy as np

from affect.gwr.config import GWRConfig
from affect.gwr.graph import REBASE_AT, SELF_STAMP, GWRGraph
from affect.gwr.inputs import NORM_TOLERANCE
from affect.io import SaveFileError, load_npz, save_npz

__all__ = ["FORMAT", "VERSION", "GWRState"]

FORMAT = "nicosim.gwr"
VERSION = 1
_STATE_KEYS = {"config", "dim", "weights", "firing", "wins", "edges", "ages", "histograms", "rng"}


class GWRState(GWRGraph):
    """A :class:`~affect.gwr.graph.GWRGraph` that saves and loads itself."""

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write the network, with its random stream, to an ``.npz`` file."""
        save_npz(path, FORMAT, VERSION, self.state_arrays())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Self:
        """Read a network written by :meth:`save`.

        Raises:
            SaveFileError: missing, truncated, corrupt or inconsistent file, or another version.
        """
        return cls.from_state_arrays(load_npz(path, FORMAT, VERSION), source=str(path))

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The whole state as plain arrays (no objects), for embedding in another archive."""
        pairs, ages = self.edges()
        n = self._n
        return {
            "config": np.array(json.dumps(asdict(self.config))),
            "dim": np.array(self.dim, dtype=np.int64),
            "weights": self._W[:n, : self.dim].copy(),
            "firing": self._h[:n].copy(),
            # 'interaction' keeps each node's last winning interaction: saved as its age.
            "wins": (self._t - self._c[:n].astype(np.int64))
            if self.config.edge_aging == "interaction"
            else self._c[:n].astype(np.int64),
            "edges": pairs,
            "ages": ages,
            "histograms": self._hist[:n].copy(),
            "rng": np.array(json.dumps(self._rng.bit_generator.state)),
        }

    @classmethod
    def from_state_arrays(cls, arrays: dict[str, np.ndarray], source: str = "GWR state") -> Self:
        """Rebuild a network from :meth:`state_arrays`, checking every array.

        Raises:
            SaveFileError: a missing or inconsistent array; the message names ``source``.
        """
        missing = sorted(_STATE_KEYS - set(arrays))
        if missing:
            raise SaveFileError(f"{source}: not a valid {FORMAT} state (missing {missing})")
        try:
            return cls._from_arrays(arrays)
        except (ValueError, TypeError) as exc:
            raise SaveFileError(f"{source}: not a valid {FORMAT} state ({exc})") from exc

    @classmethod
    def _from_arrays(cls, data: dict[str, np.ndarray]) -> Self:
        def field(name: str, shape: tuple[int, ...], kind: str) -> np.ndarray:
            arr = data[name]
            if arr.shape != shape or arr.dtype.kind not in kind:
                raise ValueError(
                    f"{name!r} has shape {arr.shape} and dtype {arr.dtype}, "
                    f"expected shape {shape} and kind {kind!r}"
                )
            if arr.dtype.kind == "f" and not np.isfinite(arr).all():
                raise ValueError(f"{name!r} holds NaN or infinite values")
            return arr

        raw: dict[str, Any] = json.loads(str(data["config"]))
        known = {f.name for f in fields(GWRConfig)}
        if not isinstance(raw, dict) or set(raw) - known:
            raise ValueError(f"unknown config entries {sorted(set(raw) - known)}")
        net = cls(int(field("dim", (), "iu")), GWRConfig(**raw))
        d, L = net.dim, net.config.num_labels
        w = data["weights"]
        n = w.shape[0] if w.ndim == 2 else -1
        w = field("weights", (n, d), "f")
        if n == 1 or n > net.config.max_nodes:
            raise ValueError(f"{n} nodes; expected 0 or 2..max_nodes={net.config.max_nodes}")
        h = field("firing", (n,), "f")
        wins = field("wins", (n,), "iu")
        pairs = data["edges"]
        pairs = field("edges", (len(pairs), 2) if pairs.ndim == 2 else (-1, 2), "iu")
        ages = field("ages", (len(pairs),), "iu")
        hist = field("histograms", (n, L), "f")
        norms = np.sqrt(np.einsum("ij,ij->i", w.astype(np.float64), w.astype(np.float64)))
        if n and norms.max() > 1.0 + NORM_TOLERANCE:
            raise ValueError("weights outside the unit ball")
        if ((h <= 0.0) | (h > 1.0)).any() or (hist < 0.0).any():
            raise ValueError("firing counters outside (0, 1] or negative histogram bins")
        if (wins < 0).any() or (wins >= REBASE_AT).any():
            raise ValueError(f"win counters outside 0..{REBASE_AT - 1}")
        i, j = pairs.T.astype(np.int64) if len(pairs) else (np.zeros(0, int), np.zeros(0, int))
        if ((i < 0) | (i >= j) | (j >= n)).any() or len(np.unique(i * n + j)) != len(i):
            raise ValueError("edges must be unique pairs i < j of node indices")
        if (ages < 0).any() or (ages > net.config.max_age).any():
            raise ValueError(f"edge ages outside 0..max_age={net.config.max_age}")
        degree = np.bincount(np.concatenate([i, j]), minlength=n)
        if (degree == 0).any():
            raise ValueError("a node without edges (the network never keeps one)")
        state = json.loads(str(data["rng"]))
        if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
            raise ValueError("random state is not a PCG64 state")
        net._rng.bit_generator.state = state
        net._n = 0
        net._allocate(max(min(16, net.config.max_nodes), n))
        net._n = n
        net._W[:n, :d] = w
        net._W[:n, d] = np.einsum("ij,ij->i", net._W[:n, :d], net._W[:n, :d])
        per_call = net.config.edge_aging == "interaction"  # the clock restarts at 0
        net._h[:n], net._c[:n], net._hist[:n] = h, -wins if per_call else wins, hist
        net._adj[np.arange(n), np.arange(n)] = True
        net._stamp[np.arange(n), np.arange(n)] = SELF_STAMP
        net._adj[i, j] = net._adj[j, i] = True
        if net.config.edge_aging != "winner":  # the clock restarts at 0: stamps are -age
            net._stamp[i, j] = net._stamp[j, i] = -ages
        else:
            net._stamp[i, j] = net._stamp[j, i] = wins[i] + wins[j] - ages
        return net
