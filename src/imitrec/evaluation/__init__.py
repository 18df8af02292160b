"""Evaluation: how well a method does, on the simulator and on recordings.

* :mod:`~imitrec.evaluation.trials` -- success rates over simulated reproductions
  (the paper's section V protocol);
* :mod:`~imitrec.evaluation.leave_one_out` -- each recorded demonstration held out in turn;
* :mod:`~imitrec.evaluation.sweep` -- success over a grid of parameters;
* :mod:`~imitrec.evaluation.ablation` -- ``robust`` with one option at a time set back;
* :mod:`~imitrec.evaluation.report` -- ``imitrec paper``: all of it as tables and figures;
* :mod:`~imitrec.evaluation.sizes`, :mod:`~imitrec.evaluation.intervals`,
  :mod:`~imitrec.evaluation.costs` -- its trial counts, how precise they are, how long it takes.
"""
