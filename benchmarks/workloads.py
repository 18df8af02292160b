"""Workloads of the benchmarks: the paper's scenes and synthetic scenes of any size.

* :func:`paper_task` -- ``place_on_coaster`` of the built-in simulator: ten
  demonstrations and test scenes with the gripper, the held cup and the coaster
  (four entities with the robot frame: "paper-sized").
* :func:`synthetic_task` -- the same action among ``objects - 2`` distractors lying
  still on the table, with any number of demonstrations and samples: how the cost
  grows with the size of the problem.
"""

from __future__ import annotations

import numpy as np

from imitrec.method.library import Library
from imitrec.poses import compose, inverse, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene

FRAME = "torso"
TABLE_Z = -0.25
GRASP = pose_from_xyz_yaw([0.0, 0.0, -0.07])


def paper_task(demos: int = 10, scenes: int = 200, seed: int = 0):
    """``place_on_coaster``: its first ``demos`` demonstrations and ``scenes`` test scenes."""
    from imitrec.evaluation.trials import subset
    from imitrec.sim import get_scenario

    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng([seed, 0]))
    cases = [scenario.test_case(np.random.default_rng([seed, 1, t])) for t in range(scenes)]
    return subset(pool, range(demos)), [case.scene for case in cases]


def _noisy(rng: np.random.Generator, poses: np.ndarray, sigma: float = 0.002) -> np.ndarray:
    out = poses.copy()
    out[..., :3] += rng.normal(0.0, sigma, out[..., :3].shape)
    return out


def _start(rng: np.random.Generator, names: list[str]) -> dict[str, np.ndarray]:
    """A start state: the gripper holding the cup, the coaster and distractors on the table."""
    gripper = pose_from_xyz_yaw(
        [rng.uniform(0.35, 0.55), rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.0)],
        rng.uniform(-0.5, 0.5),
    )
    poses = {"gripper": gripper, "cup": compose(gripper, GRASP)}
    for name in names[2:]:
        poses[name] = pose_from_xyz_yaw(
            [rng.uniform(0.45, 0.8), rng.uniform(-0.4, 0.4), TABLE_Z], rng.uniform(-np.pi, np.pi)
        )
    return poses


def synthetic_task(
    objects: int = 3, demos: int = 10, scenes: int = 50, samples: int = 50, seed: int = 0
) -> tuple[DemonstrationSet, list[Scene]]:
    """Place the held cup on the coaster among ``objects - 2`` still distractors.

    Parameters
    ----------
    objects : int
        Objects including the cup and the coaster (at least 2); entities are these,
        the gripper and the robot frame.
    demos, scenes, samples : int
        Demonstrations, test scenes, and samples per demonstration.
    """
    rng = np.random.default_rng(seed)
    names = ["gripper", "cup", "coaster"] + [f"block{i}" for i in range(objects - 2)]
    entities = {"gripper": Entity("gripper", "end_effector")}
    for name in names[1:]:
        entities[name] = Entity(name, "object", {"category": name.rstrip("0123456789")})
    demonstrations = []
    for d in range(demos):
        start = _start(rng, names)
        cup_goal = compose(start["coaster"], pose_from_xyz_yaw([0.0, 0.0, 0.06]))
        gripper_goal = compose(cup_goal, inverse(GRASP))
        s = np.linspace(0.0, 1.0, samples)[:, None]
        position = (1 - s) * start["gripper"][:3] + s * gripper_goal[:3]
        yaw0 = 2 * np.arctan2(start["gripper"][5], start["gripper"][6])
        yaw1 = 2 * np.arctan2(gripper_goal[5], gripper_goal[6])
        gripper = pose_from_xyz_yaw(position, (1 - s[:, 0]) * yaw0 + s[:, 0] * yaw1)
        tracks = {"gripper": _noisy(rng, gripper), "cup": _noisy(rng, compose(gripper, GRASP))}
        for name in names[2:]:
            tracks[name] = _noisy(rng, np.repeat(start[name][None], samples, axis=0))
        times = np.linspace(0.0, 5.0, samples)
        demonstrations.append(Demonstration(f"demo-{d:02d}", times, tracks))
    demo_set = DemonstrationSet("place_cup_on_coaster", FRAME, entities, demonstrations)
    test = [Scene(FRAME, _start(rng, names)) for _ in range(scenes)]
    return demo_set, test


def library_with(templates: int) -> Library:
    """The default library with only its first ``templates`` templates (and every expert)."""
    default = Library.default()
    return Library(default.templates[:templates], default.experts)
