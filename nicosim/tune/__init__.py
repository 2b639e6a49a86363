"""Hyper-parameter search: Optuna's TPE over the expression (DDPG) or perception (MCCNN)
settings, each trial a Dask task, the study in a journal file or a database.

:mod:`nicosim.tune.space` documents what is searched; :mod:`nicosim.tune.objectives` what a
trial computes; :func:`~nicosim.tune.run.run_tuning` runs (and resumes) the study;
:func:`~nicosim.tune.report.write_tune_report` writes ``best.json``, ``trials.csv`` and
``trials.png``.
"""
