"""The scenarios whose objects vary (:mod:`imitrec.sim.varying`): objects that come and go."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.poses import compose
from imitrec.sim import get_scenario
from imitrec.sim.scenario import gripper_holding_at
from imitrec.sim.tabletop import CUP
from imitrec.sim.varying import SAUCER

VARYING = ["mug_on_saucer", "new_red_cup", "sort_red_block"]


@pytest.mark.parametrize("name", VARYING)
def test_the_teacher_satisfies_its_own_rule(name):
    scenario = get_scenario(name)
    for seed in range(4):
        pool, truths = scenario.demonstration_pool(np.random.default_rng(seed), return_truth=True)
        assert [d.name for d in pool.demonstrations] == [f"demo-{i:02d}" for i in range(1, 11)]
        for truth in truths:
            assert scenario.success(truth.case, truth.goal), (seed, truth.name)


@pytest.mark.slow
def test_the_plate_comes_and_goes():
    scenario = get_scenario("mug_on_saucer")
    present = []
    for seed in range(30):
        pool = scenario.demonstration_pool(np.random.default_rng(seed))
        for demo in pool.demonstrations:
            seen = np.isfinite(demo.poses["plate"]).all(axis=1)
            assert seen.all() or not seen.any()  # in the whole recording or not at all
            present.append(bool(seen.any()))
            assert np.isfinite(demo.poses["saucer"]).all()
    assert abs(np.mean(present) - 1 / 3) < 0.06
    scenes = [c.scene for c in scenario.test_cases(np.random.default_rng(1), 300)]
    assert abs(np.mean(["plate" in s.poses for s in scenes]) - 1 / 2) < 0.07
    assert all({"gripper", "mug", "saucer"} <= set(s.poses) for s in scenes)


def test_mug_on_saucer_success_rule():
    scenario = get_scenario("mug_on_saucer")
    for case in scenario.test_cases(np.random.default_rng(2), 40):
        saucer, grasp = case.truth.poses["saucer"], case.truth.grasp
        top = SAUCER.top_z(saucer) + CUP.height / 2

        def mug_at(dx, dz=0.0, plate=False, case=case, saucer=saucer, top=top, grasp=grasp):
            target = [saucer[0] + dx, saucer[1], top + dz]
            if plate:
                plate_pose = case.truth.poses["plate"]
                target = [plate_pose[0], plate_pose[1], plate_pose[2] + 0.01 + CUP.height / 2]
            gripper = gripper_holding_at(np.asarray(target), 0.2, grasp)
            return {"gripper": gripper, "mug": compose(gripper, grasp)}

        assert scenario.success(case, mug_at(0.0))
        assert scenario.success(case, mug_at(0.02))
        assert not scenario.success(case, mug_at(0.05))
        assert not scenario.success(case, mug_at(0.0, dz=0.04))
        if "plate" in case.truth.poses:
            assert not scenario.success(case, mug_at(0.0, plate=True))
