"""How many trials each section of ``imitrec paper`` runs by default, and why.

The counts are sized so that ``make demo`` stays near four minutes on two cores
(:mod:`~imitrec.evaluation.costs` prices the run), each still giving the precision its
section needs (exact 95 % intervals, :mod:`~imitrec.evaluation.intervals`; the report
states them):

* section V, :data:`TRIALS` per demo count: every method against the others and
  against the paper's figures, a rate within ±4.4 points;
* in MuJoCo, :data:`PHYSICS_TRIALS` of ``paper`` and ``robust`` at the smallest and
  the largest count (a trial costs 0.04-0.45 s of CPU, a thousand decisions): where
  physics and the geometric rule part by 25 points or more, and 20/20 means at least 83 %;
* the ablation, :data:`ABLATION_TRIALS` per cell: each option's effect where it has
  one (5 to 85 points) within ±7;
* whole tasks, :data:`TASK_TRIALS` per demo count (±10), and :data:`TASK_PHYSICS_TRIALS`
  of them in MuJoCo (several steps each, 0.2-0.5 s of CPU a trial; ±31).
"""

TRIALS = 500
PHYSICS_TRIALS = 20
ABLATION_TRIALS = 200
TASK_TRIALS = 100
TASK_PHYSICS_TRIALS = 10
