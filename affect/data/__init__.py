"""Clip data sets: RAVDESS and SAVEE readers, CSV manifests of your own clips
(:mod:`affect.data.manifest`) and the synthetic actors generator."""

from __future__ import annotations

import os

from affect.data.base import ClipItem, DatasetIndex

__all__ = ["DATASETS", "ClipItem", "DatasetIndex", "read_dataset"]

DATASETS = ("synthetic", "ravdess", "savee", "manifest")


def read_dataset(name: str, root: str | os.PathLike[str]) -> DatasetIndex:
    """Index a data set folder (a manifest: its CSV file); ``synthetic`` folders are in the
    RAVDESS layout.

    Raises:
        ValueError: unknown data set name, or a bad manifest (naming its line and field).
        FileNotFoundError: missing folder or manifest.
    """
    if name in ("ravdess", "synthetic"):
        from affect.data.ravdess import read_ravdess

        index = read_ravdess(root)
        index.name = name
        return index
    if name == "savee":
        from affect.data.savee import read_savee

        return read_savee(root)
    if name == "manifest":
        from affect.data.manifest import read_manifest

        return read_manifest(root)
    raise ValueError(f"unknown data set {name!r}; use one of {', '.join(DATASETS)}")
