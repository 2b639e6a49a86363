"""Synthetic audio-visual actors, written as a RAVDESS-layout data set of real mp4 files.

* :mod:`~affect.data.synthetic.actors`: the data set (:class:`SyntheticConfig`,
  :func:`generate`, :func:`render_clip`): who acts what, clip by clip, in RAVDESS's design;
* :mod:`~affect.data.synthetic.face`: drawing a face that dlib detects, frame by frame;
* :mod:`~affect.data.synthetic.face_params`: an actor's identity, expressions and head pose;
* :mod:`~affect.data.synthetic.voice`: voiced speech whose prosody carries the emotion.
"""

from __future__ import annotations

from affect.data.synthetic.actors import (
    DRAWING,
    RAVDESS_CODES,
    SyntheticConfig,
    generate,
    render_clip,
)

__all__ = ["DRAWING", "RAVDESS_CODES", "SyntheticConfig", "generate", "render_clip"]
