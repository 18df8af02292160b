"""Baselines the paper's method is measured against (``--method``).

* ``nearest`` -- the nearest demonstration replayed in the robot frame.
* ``all-features`` -- after Abdo et al. (ICRA 2013): every feature, no selection.
* ``tpgmm`` -- a task-parameterized Gaussian model after Calinon (2016).
* ``oracle`` -- the paper's reproduction with the scenario's true candidate forced
  (evaluation only: it needs to be told the truth).
"""
