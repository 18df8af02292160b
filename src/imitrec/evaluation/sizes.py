"""How many trials each section of ``imitrec paper`` runs by default, and why.

Each count is the smallest that still gives the precision its section needs
(:mod:`~imitrec.evaluation.intervals`, exact 95 % intervals), so that ``make demo``
stays within four minutes on two cores (:mod:`~imitrec.evaluation.costs` prices it):

* section V, :data:`TRIALS` per demo count: every method against the others and
  against the paper's figures, a rate within ±4.4 points;
* in MuJoCo, :data:`PHYSICS_TRIALS` of ``paper`` and ``robust`` at the smallest and
  the largest count (a trial costs 0.05-0.5 s of CPU, a hundred times a decision):
  enough to see where physics and the geometric rule part, by 20 points or more;
* the ablation, :data:`ABLATION_TRIALS` per cell: each option's effect where it has
  one (5 to 85 points) within ±7;
* whole tasks, :data:`TASK_TRIALS` per demo count, and :data:`TASK_PHYSICS_TRIALS`
  of them in MuJoCo (each several steps in physics).
"""

TRIALS = 500
PHYSICS_TRIALS = 30
ABLATION_TRIALS = 200
TASK_TRIALS = 100
TASK_PHYSICS_TRIALS = 10
