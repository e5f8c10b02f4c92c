"""Evaluation: the one place that walks controllers over seeds and says what the walks mean.

- :mod:`~steadystep.evaluation.walks`: one episode per seed of a named controller, in worker processes;
- :mod:`~steadystep.evaluation.summary`: one controller's statistics over its walks (fall and success
  rates with Wilson intervals, attitude, decisions) and each seed's outcome (``per_seed``);
- :mod:`~steadystep.evaluation.comparison`: two controllers on the same seeds, paired (McNemar's exact
  test on the seeds where only one of them fell, or succeeded), and outcome flips under a perturbation;
- :mod:`~steadystep.evaluation.aggregate`: several training runs of one task (median, interquartile
  mean with a bootstrap interval, worst run).

Which seeds each use walks is in :mod:`steadystep.studies.seeds`. The statistics come from SciPy.
"""
