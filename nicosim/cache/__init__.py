"""What the replay, the study, the tuner and the browser study share on disk: the models.

* :mod:`~nicosim.cache.models`: the trained models a replay needs (the perception, its GWR,
  the pre-trained actor), built once per settings and cached;
* :mod:`~nicosim.cache.perception`: the perception of a clip, kept by content, so the runs of
  a study that meet the same recording perceive it once.
"""

from __future__ import annotations

__all__: list[str] = []
