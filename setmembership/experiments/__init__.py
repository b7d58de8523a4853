"""The commands' jobs: experiments built on the library, one module each.

Everything above this package is the engine (plant rows -> estimator -> set ->
centre -> controller, and the closed loop); the modules here use it to answer
questions and write reports, and :mod:`setmembership.cli` puts a command on
each of them:

* :mod:`~setmembership.experiments.paper` -- Tsao and Safonov's unfalsified
  adaptive control of the two-link arm, its runs and its claims as data
  (``setmembership reproduce``);
* :mod:`~setmembership.experiments.compare` -- ellipsoid, parallelotope and
  exact polytope against the exact set over random trials
  (``setmembership compare``);
* :mod:`~setmembership.experiments.robot` -- the closed loop on URDF arms over
  perturbed trials (``setmembership robot``);
* :mod:`~setmembership.experiments.identify` -- a measured log to
  guaranteed torque bands on its held-out part, with the report and the
  figures (``setmembership identify``), on the pipeline of
  :mod:`setmembership.identification` (log -> strips -> bound -> estimators);
* :mod:`~setmembership.experiments.output` -- what they share: the output
  directory that is replaced as a whole, the serial executor and the trial
  loop.
"""

__all__ = []  # the jobs are modules: import them by name (setmembership.experiments.paper, ...)
