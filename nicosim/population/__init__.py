"""Population studies: many simulated participants, seeds and conditions, with intervals.

A study (:class:`~nicosim.population.config.StudyConfig`) is a grid of conditions
(:mod:`nicosim.replay.conditions`) × participants (drawn from a population:
:mod:`nicosim.population.population`) × seeds.
:func:`~nicosim.population.execute.run_study` runs every replay as one Dask task writing its
own resumable folder (:mod:`nicosim.population.execute`);
:func:`~nicosim.population.report.write_study_report` turns them into ``index.html`` and
``summary.json`` with bootstrap intervals and paired tests (:mod:`nicosim.population.stats`).
"""
