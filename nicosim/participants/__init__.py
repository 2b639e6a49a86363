"""The simulated participants, as the replay, the study and the tuner all use them.

* :mod:`~nicosim.participants.story`: what they tell (the stories, dialogue by dialogue);
* :mod:`~nicosim.participants.profile`: who they are and how faithfully they show the story's
  emotion (:class:`~nicosim.participants.profile.ExpressivityProfile`);
* :mod:`~nicosim.participants.population`: the population a study draws them from;
* :mod:`~nicosim.participants.recordings`: where their clips come from (synthetic actors or a data
  set).
"""

from __future__ import annotations

__all__: list[str] = []
