"""Write the shipped whole-task example: pick the cup up, put it on the coaster, withdraw.

Eight recordings of the whole task with the gripper's opening, made by a few lines of
numpy, and written the way real recordings come: the fingers start where a
simulator's reset leaves them (4 cm apart, neither open nor closed) until the person
opens them (8.5 cm); the gripper closes on the cup (6.5 cm), carries it onto the
coaster, opens and withdraws 12 cm up.  Two recordings stop early, as recordings
stopped when the task succeeded do: one with the cup still held, one during the
release.  A few millimetres of marker noise, a little noise on the opening.  Also a
new scene (the gripper reset half-open, as a robot would see it before starting), and
the scene it sees after step 1 went as planned (for ``--step 2``).
Run from the repository:

    python examples/make_whole_task.py
"""

from pathlib import Path

import numpy as np

from imitrec.files import (
    dumps,
    load_demonstrations,
    save_demonstrations,
    scene_to_dict,
    write_atomic,
)
from imitrec.poses import compose, inverse, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene
from imitrec.task import Task

HERE = Path(__file__).parent / "whole_task"
TABLE = -0.255  # table height in the torso frame, metres
GRASP = pose_from_xyz_yaw([0.0, 0.0, -0.07])  # the cup in the gripper frame when held
ON_COASTER = pose_from_xyz_yaw([0.0, 0.0, 0.055])  # the cup's centre on the coaster
RESET, OPEN, ON_CUP = 0.04, 0.085, 0.065  # finger openings, metres
ENTITIES = {
    "gripper": Entity("gripper", "end_effector"),
    "cup": Entity("cup", "object", {"category": "cup"}),
    "coaster": Entity("coaster", "object", {"category": "coaster"}),
}
PERIOD = 0.1  # seconds per sample


def path(start, goal, samples):
    """A minimum-jerk straight path ``(samples, 7)`` from ``start`` to ``goal`` (yaw only)."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    blend = s**3 * (10 - 15 * s + 6 * s**2)
    yaw = [np.arctan2(2 * p[6] * p[5], 1 - 2 * p[5] ** 2) for p in (start, goal)]
    position = (1 - blend) * start[:3] + blend * goal[:3]
    return pose_from_xyz_yaw(position, (1 - blend[:, 0]) * yaw[0] + blend[:, 0] * yaw[1])


def change(samples, start, end):
    """The opening going from ``start`` to ``end`` over ``samples`` samples."""
    s = np.linspace(0.0, 1.0, samples)
    return start + (end - start) * s**2 * (3 - 2 * s)


def demonstration(name, rng, stop=None):
    """One recording; ``stop`` ends it at that sample (a recording stopped early)."""
    cup = pose_from_xyz_yaw(
        [rng.uniform(0.45, 0.65), rng.uniform(0.05, 0.3), TABLE + 0.055], rng.uniform(-3, 3)
    )
    coaster = pose_from_xyz_yaw(
        [rng.uniform(0.45, 0.75), rng.uniform(-0.3, -0.05), TABLE], rng.uniform(-3, 3)
    )
    start = pose_from_xyz_yaw(
        [rng.uniform(0.35, 0.6), rng.uniform(-0.35, 0.35), TABLE + rng.uniform(0.2, 0.35)],
        rng.uniform(-0.6, 0.6),
    )
    at_cup = compose(cup, inverse(GRASP))
    placed = compose(coaster, ON_COASTER)
    at_coaster = compose(placed, inverse(GRASP))
    away = compose(at_coaster, pose_from_xyz_yaw([0.0, 0.0, 0.12]))
    pieces = [  # (gripper poses, openings)
        (np.repeat(start[None], 10, 0), np.r_[np.full(9, RESET), OPEN]),  # the reset, 1 s
        (path(start, at_cup, 20), np.full(20, OPEN)),
        (np.repeat(at_cup[None], 6, 0), change(6, OPEN, ON_CUP)),
        (path(at_cup, at_coaster, 25), np.full(25, ON_CUP)),
        (np.repeat(at_coaster[None], 6, 0), change(6, ON_CUP, OPEN)),
        (path(at_coaster, away, 15), np.full(15, OPEN)),
    ]
    gripper = np.concatenate([p for p, _ in pieces])
    opening = np.concatenate([o for _, o in pieces])
    held_from, held_to = 35, 61  # the fingers closed on the cup, then carrying it
    cup_track = np.repeat(cup[None], len(gripper), 0)
    cup_track[held_from:held_to] = compose(gripper[held_from:held_to], GRASP)
    cup_track[held_to:] = placed
    poses = {
        "gripper": gripper,
        "cup": cup_track,
        "coaster": np.repeat(coaster[None], len(gripper), 0),
    }
    for entity in ("cup", "coaster"):
        poses[entity] = poses[entity].copy()
        poses[entity][:, :3] += rng.normal(0.0, 0.0005, (len(gripper), 3))
    opening = np.clip(opening + rng.normal(0.0, 0.0003, len(opening)), 0.0, None)
    last = len(gripper) if stop is None else stop + 1
    times = np.arange(last) * PERIOD
    return Demonstration(
        name, times, {n: t[:last] for n, t in poses.items()}, {"gripper": opening[:last]}
    )


def main():
    rng = np.random.default_rng(24)
    stops = {3: 50, 6: 64}  # demo-04 stops carrying the cup, demo-07 during the release
    demos = [demonstration(f"demo-{i + 1:02d}", rng, stops.get(i)) for i in range(8)]
    HERE.mkdir(exist_ok=True)
    save_demonstrations(
        DemonstrationSet("pick_and_place", "torso", ENTITIES, demos), HERE / "pick_and_place.json"
    )
    scene = Scene(
        "torso",
        {
            "gripper": pose_from_xyz_yaw([0.5, -0.1, TABLE + 0.3], 0.2),
            "cup": pose_from_xyz_yaw([0.58, 0.2, TABLE + 0.055], 1.0),
            "coaster": pose_from_xyz_yaw([0.62, -0.2, TABLE], -0.5),
        },
        openings={"gripper": RESET},
    )
    write_atomic(HERE / "scene.json", dumps(scene_to_dict(scene)) + "\n")
    # what the robot sees after step 1 went as planned: the gripper at the cup, closed on it
    plan = Task("robust").fit(load_demonstrations(HERE / "pick_and_place.json")).reproduce(scene)
    after = plan.steps[1].scene
    after = Scene(after.frame, after.poses, openings={"gripper": ON_CUP})
    write_atomic(HERE / "after_step_1.json", dumps(scene_to_dict(after)) + "\n")


if __name__ == "__main__":
    main()
