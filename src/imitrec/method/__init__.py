"""The paper's method: what to imitate in one point-to-point action.

The modules follow the pipeline of Abdo et al. (ICRA 2014), in order:

* :mod:`~imitrec.method.features` -- feature functions, Eq. (1)-(5);
* :mod:`~imitrec.method.histograms` -- start/end histograms and their entropy, Eq. (6)-(8);
* :mod:`~imitrec.method.held` -- the object held by the gripper (detected, not declared),
  and :mod:`~imitrec.method.grasps` how it sits in the gripper;
* :mod:`~imitrec.method.templates` and :mod:`~imitrec.method.experts` -- feature templates
  and the experts' relevance functions, the rating matrix of Eq. (9)
  (:mod:`~imitrec.method.library` loads both);
* :mod:`~imitrec.method.selection` -- model selection, Eq. (10)-(11);
* :mod:`~imitrec.method.reproduction` -- the nearest demonstration mapped into the
  chosen frames, Eq. (12);
* :mod:`~imitrec.method.stages` -- the method as a pipeline of named stages, each with
  its settings and a typed result; :mod:`~imitrec.method.fitted` their results, the
  public read of a fitted model;
* :mod:`~imitrec.method.parameters` -- every hyper-parameter declared once (the two
  presets' values, its range, its stage);
* :mod:`~imitrec.method.what_to_imitate` -- the estimator that builds and runs the
  stages (``--method paper``), and :mod:`~imitrec.method.robust` the same estimator
  with the project's preset (``--method robust``), whose options live in
  :mod:`~imitrec.method.denoising` and :mod:`~imitrec.method.regression`;
* :mod:`~imitrec.method.decision` -- what a reproduction returns.
"""

__all__ = ["WhatToImitate"]


def __getattr__(name: str):
    # imported on first use, so that the light modules (``parameters``) load alone
    if name == "WhatToImitate":
        from .what_to_imitate import WhatToImitate

        return WhatToImitate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
