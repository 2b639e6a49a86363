"""What a replay writes for people to read: numbers, pages, figures and videos.

* :mod:`~nicosim.replay.output.summary`: the paper's measures of a replay's rows;
* :mod:`~nicosim.replay.output.report`: ``summary.json`` and ``index.md``;
* :mod:`~nicosim.replay.output.page`: ``index.html``, the page a researcher opens first;
* :mod:`~nicosim.replay.output.criteria`: what "appropriate" means, in words, on the pages;
* :mod:`~nicosim.replay.output.figures`: the plots;
* :mod:`~nicosim.replay.output.drawing`: the story video's frame layout, captions and mood
  chart; :mod:`~nicosim.replay.output.video` the story video,
  :mod:`~nicosim.replay.output.eye_video` what the left eye saw;
* :mod:`~nicosim.replay.output.participant_files`: what one participant's folder gets once their
  stories are told (their mood figure and videos).
"""

from __future__ import annotations

__all__: list[str] = []
