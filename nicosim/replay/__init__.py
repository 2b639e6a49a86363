"""The simulated user study: synthetic participants tell NICO stories, and their ratings close
the loop (the paper's section III-B), as ``nicosim replay`` runs it.

The package, in the order a replay uses it:

* :mod:`~nicosim.replay.config`: what a replay is (:class:`ReplayConfig`, ``settings.json``),
  :mod:`~nicosim.replay.plan`: what follows from it (participants, stories, models);
  :mod:`~nicosim.replay.api`: the one entry point, :func:`run_replay`;
* :mod:`~nicosim.participants.story`: the stories (TOML), dialogue by dialogue;
* :mod:`~nicosim.participants.profile`: the participants (expressivity profiles) and their
  recordings;
* :mod:`~nicosim.cache.models`: the trained models a replay needs, built once and cached;
* :mod:`~nicosim.replay.run`: the replay of every participant, each a
  :mod:`~nicosim.replay.jobs` job, in parallel worker processes (:mod:`~nicosim.replay.pool`);
* :mod:`~nicosim.replay.conditions`: the conditions, each a strategy (a face policy, ...);
* :mod:`~nicosim.replay.session`: one participant's dialogues through the whole chain;
* :mod:`~nicosim.replay.rating` and :mod:`~nicosim.replay.raters`: the participant's and the
  annotators' ratings, and the online learning from them;
* :mod:`~nicosim.replay.state`: the resumable state on disk; :mod:`~nicosim.replay.record`:
  the record of one dialogue, from its stages; :mod:`~nicosim.replay.log`: its row in
  ``log.jsonl`` and the names of every output file;
* :mod:`~nicosim.replay.output.summary`, :mod:`~nicosim.replay.output.report`,
  :mod:`~nicosim.replay.output.figures`, :mod:`~nicosim.replay.output.drawing`,
  :mod:`~nicosim.replay.output.video`: the numbers, the page, the figures and the story videos.

Lower modules never import higher ones: ``log`` and ``story`` import nothing of the replay;
``run`` imports ``pool`` and ``jobs``, ``jobs`` the session, which imports rating, state and
the rest; ``report`` and ``api`` sit on top.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "FaceInput",
    "FacePolicy",
    "ReplayConfig",
    "ReplayResult",
    "resumed_config",
    "run_replay",
]

_WHERE = {
    "FaceInput": "conditions",
    "FacePolicy": "conditions",
    "ReplayConfig": "config",
    "ReplayResult": "api",
    "resumed_config": "api",
    "run_replay": "api",
}


def __getattr__(name: str) -> Any:
    # The entry point imports torch and the perception: load it only when it is asked for, so
    # ``nicosim.participants.story`` or ``.log`` stay light to import.
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"nicosim.replay.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'nicosim.replay' has no attribute {name!r}")
