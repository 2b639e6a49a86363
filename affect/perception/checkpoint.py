"""Saving and loading a trained MCCNN with its front-end settings and label order.

A checkpoint is a plain dict of tensors and primitives written atomically by ``torch.save``
and read with ``weights_only=True`` (no arbitrary code is unpickled). It carries a format
name and version, the network config, the face and audio front-end configs and the emotion
order, so a network is never run on inputs it was not trained for. A network on the FER2013
vision channel also carries that network's Keras ``model_config`` (JSON text) and, in its
weights, the FER2013 network's own (fine-tuned or not): it loads without the weights file.

Version 2 added the vision channel; a version 1 file is the paper's vision channel and loads
as such.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import torch

from affect.emotions import EMOTIONS
from affect.io import SaveFileError, atomic_write, load_torch, same_format
from affect.perception.audio import AudioConfig
from affect.perception.face_crops import FaceConfig
from affect.perception.mccnn import MCCNN, MCCNNConfig

__all__ = ["FORMAT", "VERSION", "Checkpoint", "load_checkpoint", "save_checkpoint"]

FORMAT = "nicosim.mccnn"
VERSION = 2
_READS = (1, 2)
_EXPECTED = "the mccnn.pt that `nicosim train perception` writes"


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


def _fer_net(text: Any, path: Path) -> Any:
    """The FER2013 network's architecture from the checkpoint (its weights come after)."""
    from affect.errors import InvalidInput
    from affect.perception.fer2013 import FER2013Net

    if not isinstance(text, str) or not text:
        raise SaveFileError(f"{path}: a fer2013 vision checkpoint without its vision_model")
    try:
        return FER2013Net(json.loads(text), source=f"{path}: vision_model")
    except (InvalidInput, ValueError, KeyError, TypeError, IndexError) as exc:
        raise SaveFileError(f"{path}: bad vision_model ({exc})") from exc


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
        "vision_model": json.dumps(model.fer.keras_config) if model.fer is not None else "",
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
    data = load_torch(p, "checkpoint", _EXPECTED)
    if not isinstance(data, dict) or not same_format(data.get("format"), FORMAT):
        raise SaveFileError(
            f"{p}: not an MCCNN checkpoint (format "
            f"{data.get('format') if isinstance(data, dict) else None!r}); expected {_EXPECTED}"
        )
    if data.get("version") not in _READS:
        raise SaveFileError(
            f"{p}: MCCNN checkpoint version {data.get('version')}, this code "
            f"reads versions {', '.join(map(str, _READS))}"
        )
    if tuple(data.get("emotions", ())) != EMOTIONS:
        raise SaveFileError(
            f"{p}: label order {data.get('emotions')} differs from {list(EMOTIONS)}"
        )
    raw = data.get("config")
    if data.get("version") == 1 and isinstance(raw, dict):
        raw = {**raw, "vision": "paper"}  # version 1 had only the paper's vision channel
    config = _build(MCCNNConfig, raw, p, "network config")
    if expect is not None and config != expect:
        raise SaveFileError(
            f"{p}: trained with another network config ({config}); expected {expect}"
        )
    model = MCCNN(
        config, fer=_fer_net(data.get("vision_model"), p) if config.vision == "fer2013" else None
    )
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
