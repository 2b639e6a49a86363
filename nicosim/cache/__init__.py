"""What the replay, the study, the tuner and the browser study share on disk: the models.

* :mod:`~nicosim.cache.models`: the trained models a replay needs (the perception, its GWR,
  the pre-trained actor), built once per settings and cached;
* :mod:`~nicosim.cache.perception`: the perception of a clip, kept by content, so the runs of
  a study that meet the same recording perceive it once.
"""

from __future__ import annotations

import os
from pathlib import Path

from affect.runtime import user_cache

__all__ = ["cache_root"]


def cache_root() -> Path:
    """The models cache folder: ``$NICOSIM_CACHE``, else :func:`affect.runtime.user_cache`
    (``$XDG_CACHE_HOME/nicosim``, else ``~/.cache/nicosim``); the one reader of
    ``NICOSIM_CACHE``."""
    override = os.environ.get("NICOSIM_CACHE")
    return Path(override) if override else user_cache()
