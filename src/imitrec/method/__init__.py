"""The paper's method: what to imitate in one point-to-point action.

The modules follow the pipeline of Abdo et al. (ICRA 2014), in order:

* :mod:`~imitrec.method.features` -- feature functions, Eq. (1)-(5);
* :mod:`~imitrec.method.histograms` -- start/end histograms and their entropy, Eq. (6)-(8);
* :mod:`~imitrec.method.held` -- the object held by the gripper (detected, not declared);
* :mod:`~imitrec.method.templates` and :mod:`~imitrec.method.experts` -- feature templates
  and the experts' relevance functions, the rating matrix of Eq. (9)
  (:mod:`~imitrec.method.library` loads both);
* :mod:`~imitrec.method.selection` -- model selection, Eq. (10)-(11);
* :mod:`~imitrec.method.reproduction` -- the nearest demonstration mapped into the
  chosen frames, Eq. (12);
* :mod:`~imitrec.method.what_to_imitate` -- the estimator that chains them
  (``--method paper``), and :mod:`~imitrec.method.robust` the project's improved
  defaults (``--method robust``), whose options live in
  :mod:`~imitrec.method.denoising` and :mod:`~imitrec.method.regression`;
* :mod:`~imitrec.method.decision` -- what a reproduction returns.
"""

from .what_to_imitate import WhatToImitate

__all__ = ["WhatToImitate"]
