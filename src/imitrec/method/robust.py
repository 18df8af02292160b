"""``--method robust``: the paper's method with the project's improvements switched on.

Every improvement is a named option of :class:`~imitrec.method.what_to_imitate.WhatToImitate`
(off there, so ``--method paper`` stays faithful); this class is the same estimator
with the ``robust`` preset of :data:`~imitrec.method.parameters.PRESETS`.  What each
one fixes (measured in the README and the report):

* ``smoothing=1`` -- a column of Eq. (6) holding one demonstration had zero
  entropy whatever the feature meant; the column is now smoothed towards the
  end distribution of all demonstrations (Dirichlet pseudo-count 1).
* ``bin_scale=0.1`` -- fixed 2 cm bins depend on units and scale; length bins are
  a tenth of the median spread of the start values, in the data's own units.
* ``context_weight=1`` -- two-sided goals (the cup opposite the fork) need the
  arrangement of the other objects: the nearest demonstration of Eq. (12) is now
  the nearest in context too (other objects relative to the candidate's frames).
* ``neighbours=None`` -- one demonstration's end carries its marker noise into the
  goal; the goal combines the goals mapped from every demonstration that agrees
  with the nearest one (never across the two sides of a two-sided goal).
* ``regression=True`` -- a person's end can depend on the start (overshooting
  further the longer the reach); the agreeing goals are regressed on the start
  features, the ridge penalty chosen by leave-one-out on the demonstrations, and
  simply averaged when no dependence predicts held-out demonstrations better
  (:mod:`imitrec.method.regression`).
* ``denoise=True`` -- marker noise on objects at rest and on the held object is
  averaged out over each demonstration (:mod:`imitrec.method.denoising`).
* ``nudges=True`` -- an object pushed before the grasp (a cube nudged 1-2 cm, as in
  robosuite's teleoperated Lift recordings) passed the test of objects at rest and was
  averaged, its end pose put between where it stood and where it was grasped; an
  object whose rest position shifts beyond its noise is left as recorded
  (:func:`~imitrec.method.denoising.shifted`).
* ``contact_ties=True`` -- with fixed objects and few demonstrations several relations
  explain the demonstrations equally, and the paper's tie-break (library and declaration
  order) could express a nut's goal relative to the other nut; ties now go to the frame
  nearest to where the mover ends (:mod:`imitrec.method.contact`), and ``--explain``
  says the demonstrations could not tell them apart.
* ``drop_unobserved_yaw`` stays off: dropping the yaw of a point without
  orientation (pbdlib's drawings) measured no gain once the bins are scaled.
* ``round_objects=True`` -- a bowl's marker yaw is arbitrary: objects whose
  relation turns one for one with their yaw are found round, and their frames take
  the robot's axes (or the gripper's heading) (:mod:`imitrec.method.round_objects`).
* ``tilt=True`` -- the features see roll and pitch as well as yaw, so that pouring
  and an upright carry differ.
* ``tilt_reward`` stays True (not yet changed): with False, the roll and pitch ``tilt``
  adds are judged (their entropy counts) but not rewarded in Eq. (10) -- constant for
  everything upright, they reward templates with more poses for their size alone (a cup
  to go opposite a knife went to the robot's frame); measured, False also costs
  ``task_stack_blocks`` about one point at 5 demonstrations, so it is not robust's yet
  (:func:`~imitrec.method.stages.candidates.added_tilts`).
* ``uninformative_reward`` stays True (not yet changed): with False, features within a
  bin in every frame (:func:`~imitrec.method.selection.uninformative_features`) earn no
  reward and are no regressors of the goal; measured, it restores the knife variant of
  ``set_table`` but costs ``task_stack_blocks`` at 5 demonstrations 1-3 trials of 400
  (seeds 0 and 1), so it is not robust's yet.
* ``fair_support=True`` -- an entropy from 2 demonstrations is at most ln 2, one from 5
  reaches ln 5: a relation to an object missing from some demonstrations (a plate in a
  third of them) looked more certain by its support alone; a demonstration that did
  not see a feature now counts as an end of its own
  (:func:`~imitrec.method.histograms.unseen_as_outcomes`).
* ``property_roles=True`` -- a different red block in each demonstration, or a red cup
  never demonstrated in the new scene: no binding by name explains them; roles may
  also be bound by a rule over the declared properties ("the object whose color is
  red"), learnt from the demonstrations (:mod:`imitrec.method.property_roles`).
* ``grasped_frame=True`` -- a reaching step of a whole task ends with the fingers
  closing on an object the task layer knows (the next step holds it); with five
  demonstrations the grasped object's relation, which varies with the grasp, could
  look less certain than an unrelated object's: the step is reproduced in the
  grasped object's frame alone.  Demonstrations without a grasp at their end
  decide as before.
* ``resting_heights``, ``grasp_approach`` and ``grasp_by_contact`` (whole tasks only)
  are options of the task layer, on :class:`~imitrec.task.Task`, on there for ``robust``.
* ``grasp_prior=True`` -- the grasp seen in the new scene is a single noisy marker
  observation; it is fused with the demonstrations' grasps by precision.
* ``trajectory_smoothing=0.15`` -- the reproduced trajectory replayed the
  teacher's jitter (2-3 mm zig-zags as the hand settles); it is filtered with a
  Gaussian of 0.15 s, its start and goal kept exactly.  Goals do not change.
"""

from __future__ import annotations

from .what_to_imitate import WhatToImitate


class RobustWhatToImitate(WhatToImitate):
    """:class:`~imitrec.method.what_to_imitate.WhatToImitate` with the ``robust`` preset:
    the same estimator, its defaults the ``robust`` values of
    :data:`~imitrec.method.parameters.PARAMETERS`."""

    name = "robust"
    preset = "robust"
