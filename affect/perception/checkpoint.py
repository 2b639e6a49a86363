"""Saving and loading a trained MCCNN with its front-end settings and label order.

A checkpoint is a plain dict of tensors and primitives written atomically by ``torch.save``
and read with ``weights_only=True`` (no arbitrary code is unpickled). It carries a format
name and version, the network config, the face and audio front-end configs and the emotion
order, so a network is never run on inputs it was not trained for.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import torch

from affect.emotions import EMOTIONS
from affect.io import SaveFileError, atomic_write, same_format
from affect.perception.audio import AudioConfig
from affect.perception.faces import FaceConfig
from affect.perception.mccnn import MCCNN, MCCNNConfig

__all__ = ["FORMAT", "VERSION", "Checkpoint", "load_checkpoint", "save_checkpoint"]

FORMAT = "nicosim.mccnn"
VERSION = 1


@dataclass(frozen=True)
class Checkpoint:
    """A loaded network and everything needed to feed it."""

    model: MCCNN
    """The network, in eval mode."""
    face_config: FaceConfig
    """Face front-end it was trained with."""
    audio_config: AudioConfig
    """Audio front-end it was trained with."""
    info: dict[str, Any]
    """Training metadata (data set, seed, metrics)."""


def _plain(obj: Any) -> Any:
    if isinstance(obj, tuple | list):
        return [_plain(v) for v in obj]
    return obj


def _tuples(obj: Any) -> Any:
    if isinstance(obj, list):
        return tuple(_tuples(v) for v in obj)
    return obj


def _build(cls: type, data: Any, path: Path, what: str) -> Any:
    if not isinstance(data, dict):
        raise SaveFileError(f"{path}: {what} is missing")
    names = {f.name for f in fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise SaveFileError(f"{path}: {what} has unknown fields {sorted(unknown)}")
    try:
        return cls(**{k: _tuples(v) for k, v in data.items()})
    except (TypeError, ValueError) as exc:
        raise SaveFileError(f"{path}: bad {what} ({exc})") from exc


def save_checkpoint(
    path: str | os.PathLike[str],
    model: MCCNN,
    face_config: FaceConfig,
    audio_config: AudioConfig,
    info: dict[str, Any] | None = None,
) -> None:
    """Atomically write ``model`` and its front-end configs to ``path``."""
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "emotions": list(EMOTIONS),
        "config": _plain(asdict(model.config)),
        "face_config": asdict(face_config),
        "audio_config": asdict(audio_config),
        "info": info or {},
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
    }
    with atomic_write(path) as fh:
        torch.save(payload, fh)


def load_checkpoint(path: str | os.PathLike[str], expect: MCCNNConfig | None = None) -> Checkpoint:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Args:
        path: the file.
        expect: if given, the network config the caller needs; another one is refused.

    Raises:
        SaveFileError: missing, corrupt, another format or version, another label order,
            another config than ``expect``, or weights that do not fit the config.
    """
    p = Path(path)
    if not p.is_file():
        raise SaveFileError(f"{p}: no such checkpoint")
    try:
        data = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for bad files; all mean "unreadable"
        raise SaveFileError(
            f"{p}: not a readable checkpoint ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else ''})"
        ) from exc
    if not isinstance(data, dict) or not same_format(data.get("format"), FORMAT):
        raise SaveFileError(
            f"{p}: not an MCCNN checkpoint (format "
            f"{data.get('format') if isinstance(data, dict) else None!r})"
        )
    if data.get("version") != VERSION:
        raise SaveFileError(
            f"{p}: MCCNN checkpoint version {data.get('version')}, this code "
            f"reads version {VERSION}"
        )
    if tuple(data.get("emotions", ())) != EMOTIONS:
        raise SaveFileError(
            f"{p}: label order {data.get('emotions')} differs from {list(EMOTIONS)}"
        )
    config = _build(MCCNNConfig, data.get("config"), p, "network config")
    if expect is not None and config != expect:
        raise SaveFileError(
            f"{p}: trained with another network config ({config}); expected {expect}"
        )
    model = MCCNN(config)
    try:
        model.load_state_dict(data["state_dict"], strict=True)
    except (RuntimeError, KeyError) as exc:
        raise SaveFileError(
            f"{p}: weights do not fit the network config ({str(exc).splitlines()[0]})"
        ) from exc
    model.eval()
    return Checkpoint(
        model,
        _build(FaceConfig, data.get("face_config"), p, "face config"),
        _build(AudioConfig, data.get("audio_config"), p, "audio config"),
        dict(data.get("info", {})),
    )
