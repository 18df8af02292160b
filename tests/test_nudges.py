"""Objects pushed before the grasp (``robust``'s ``nudges``): a cube nudged 1-2 cm by the
fingers before they close on it is not averaged as if at rest, so the grasp learnt
relative to it is where the person grasped."""

from __future__ import annotations

import json

import numpy as np
import pytest
import taskfactory
from factories import write_demonstrations

from imitrec.cli import main
from imitrec.method.denoising import denoise, shifted
from imitrec.method.held import HeldDetection
from imitrec.scene import DemonstrationSet


def nudged_task(seed: int = 0, n: int = 6) -> DemonstrationSet:
    """Pick and place, the cup pushed 1.5-2 cm before the grasp in every other demonstration."""
    rng = np.random.default_rng(seed)
    demos = [
        taskfactory.pick_and_place_demonstration(
            f"demo-{d + 1:02d}", rng, nudge=rng.uniform(0.015, 0.02) if d % 2 == 0 else 0.0
        )
        for d in range(n)
    ]
    base = taskfactory.pick_and_place(np.random.default_rng(seed), n=2)
    return DemonstrationSet(base.action, base.frame, base.entities, demos)


def test_a_pushed_track_is_shifted_one_at_rest_is_not():
    rng = np.random.default_rng(1)
    rest = rng.normal(0.0, 0.003, (2000, 60, 3))
    pushed = rng.normal(0.0, 0.003, (200, 60, 3))
    pushed[:, 30:, 0] += 0.015
    assert shifted(rest).sum() <= 2 and shifted(pushed).all()
    exact = np.zeros((2, 40, 3))
    exact[1, 30:, 1] = 0.01  # no noise at all (a simulator's states): any move counts
    assert shifted(exact).tolist() == [False, True]
    assert not shifted(np.zeros((1, 3, 3))).any()  # too few samples to tell


def test_denoise_keeps_the_pushed_cup_where_it_was_grasped_only_with_nudges():
    demos = nudged_task()
    # the reaching step: up to the grasp, the cup not held
    first = demos.demonstrations[0]
    grasp = 20 + 4 + 1
    reach = DemonstrationSet(
        demos.action,
        demos.frame,
        demos.entities,
        [type(first)(d.name, d.times[:grasp], {k: v[:grasp] for k, v in d.poses.items()}, {})
         for d in demos.demonstrations],
    )  # fmt: skip
    held = {"gripper": None}
    before = denoise(reach, held, HeldDetection())
    after = denoise(reach, held, HeldDetection(), nudges=True)
    truth = first.poses["cup"][grasp - 1, :3]
    assert np.linalg.norm(before.demonstrations[0].poses["cup"][-1, :3] - truth) > 0.005
    assert np.linalg.norm(after.demonstrations[0].poses["cup"][-1, :3] - truth) < 0.003
    # a demonstration without a push is averaged as before
    for d in (1, 3, 5):
        np.testing.assert_array_equal(
            before.demonstrations[d].poses["cup"], after.demonstrations[d].poses["cup"]
        )


@pytest.mark.slow
def test_grasps_from_nudged_recordings_land_within_2_cm_as_often_as_every_baseline(
    tmp_path, capsys
):
    demos = nudged_task()
    path = write_demonstrations(tmp_path / "nudged.json", demos)
    within = {}
    for method in ("robust", "paper", "tpgmm", "nearest"):
        hits = 0
        for demo in demos.demonstrations:
            scene, rest = tmp_path / f"{demo.name}.json", tmp_path / f"rest-{demo.name}.json"
            argv = ["make-scene", path, "--demo", demo.name, "-o", scene, "--rest", rest]
            assert main([str(a) for a in argv]) == 0
            out = tmp_path / "plan.json"
            argv = ["reproduce", rest, scene, "--method", method, "-o", out]
            assert main([str(a) for a in argv]) == 0
            goal = json.loads(out.read_text(encoding="utf-8"))["steps"][0]["goal"]["gripper"]
            grasped = demo.poses["gripper"][20, :3]  # where the person closed on the cup
            hits += np.linalg.norm(np.array(goal["position"]) - grasped) <= 0.02
        within[method] = hits
    capsys.readouterr()
    assert within["robust"] == len(demos.demonstrations)
    assert all(within["robust"] >= n for n in within.values()), within
