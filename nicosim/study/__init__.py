"""Population studies: many simulated participants, seeds and conditions, with intervals.

A study (:class:`~nicosim.study.config.StudyConfig`) is a grid of conditions
(:mod:`nicosim.replay.conditions`) × participants (drawn from a population:
:mod:`nicosim.participants.population`) × seeds.
:func:`~nicosim.study.execute.run_study` runs every replay as one Dask task writing its
own resumable folder (:mod:`nicosim.study.execute`);
:func:`~nicosim.study.report.write_study_report` turns them into ``index.html`` and
``summary.json`` with bootstrap intervals and paired tests (:mod:`nicosim.study.stats`).
"""
