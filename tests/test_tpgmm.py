"""The ``tpgmm`` baseline: a product of per-frame Gaussians of the goal."""

from __future__ import annotations

import numpy as np

from imitrec.evaluation.trials import subset
from imitrec.methods import make_method
from imitrec.poses import pose_is_missing
from imitrec.sim import get_scenario


def test_a_held_object_missing_from_the_nearest_demonstration_is_not_its_goal():
    # sort_red_block: a different red block is held in each demonstration, so the
    # object detected as held ends unseen in most of them; the nearest start was once
    # such a one, and its missing end pose crashed the goal's tilt (zero-norm quaternion)
    scenario = get_scenario("sort_red_block")
    demos = subset(scenario.demonstration_pool(np.random.default_rng(1)), range(8))
    estimator = make_method("tpgmm").fit(demos)
    moving = estimator.entity_index_[estimator.moving_]
    seen = ~pose_is_missing(estimator.end_poses_[:, moving])
    assert 0 < seen.sum() < len(seen)  # the case: seen at the end of some only
    rng = np.random.default_rng(101)
    names = [d.name for d in demos.demonstrations]
    for _ in range(10):
        decision = estimator.reproduce(scenario.test_case(rng).scene)
        assert all(np.isfinite(pose).all() for pose in decision.goal.values())
        assert seen[names.index(decision.demonstration)]
