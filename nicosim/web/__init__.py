"""Real people rate NICO in a browser: the annotators' study of a finished replay.

``nicosim annotate OUT`` serves the evaluation interactions of the replay in ``OUT`` to
independent annotators (the paper's ten annotators, section III-B), from a study folder
``OUT/study/``:

- :mod:`nicosim.web.stimuli` cuts one short MP4 per evaluation interaction and actor (the
  participant's clip, then NICO's response), blind to participant and actor.
- :mod:`nicosim.web.tokens` makes the personal links and each annotator's trial order.
- :mod:`nicosim.web.store` keeps trials, annotators and ratings in SQLite (WAL), with one
  writer thread that commits in groups and acknowledges a rating only once it is on disk.
- :mod:`nicosim.web.study` is the study folder: made once from the replay, then opened.
- :mod:`nicosim.web.results` turns the stored ratings into the paper's measures.
- :mod:`nicosim.web.app` is the web application (Starlette, plain HTML and JS pages),
  :mod:`nicosim.web.files` the only way it serves files, :mod:`nicosim.web.serve` runs it
  on uvicorn.

The participant's page of ``nicosim replay --reward web`` is :mod:`nicosim.web.participant_page`,
whose rater meets the server at a :mod:`nicosim.web.desk`; a live participant (``--live``)
adds :mod:`nicosim.web.take` (one recording's rules and perception),
:mod:`nicosim.web.uploads` (the session's recordings, from the page's uploads) and
:mod:`nicosim.web.live` (the upload and preview routes).

Nothing here imports MuJoCo except the stimulus cutter, and only when it runs.
"""

from __future__ import annotations

__all__: list[str] = []
