"""Clip data sets: RAVDESS and SAVEE readers and the synthetic actors generator."""

from __future__ import annotations

import os

from affect.data.base import ClipItem, DatasetIndex

__all__ = ["DATASETS", "ClipItem", "DatasetIndex", "read_dataset"]

DATASETS = ("synthetic", "ravdess", "savee")


def read_dataset(name: str, root: str | os.PathLike[str]) -> DatasetIndex:
    """Index a data set folder; ``synthetic`` folders are in the RAVDESS layout.

    Raises:
        ValueError: unknown data set name.
        FileNotFoundError: missing folder.
    """
    if name in ("ravdess", "synthetic"):
        from affect.data.ravdess import read_ravdess

        index = read_ravdess(root)
        index.name = name
        return index
    if name == "savee":
        from affect.data.savee import read_savee

        return read_savee(root)
    raise ValueError(f"unknown data set {name!r}; use one of {', '.join(DATASETS)}")
