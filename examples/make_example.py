"""Write the shipped example: placing a grasped cup on a coaster.

Six demonstrations and one new scene, made by a few lines of numpy so that anyone
can read how they came about: the coaster lies somewhere on the table, the gripper
starts somewhere above it holding the cup 7 cm below its tool frame, and the
teacher moves it along a straight, minimum-jerk path until the cup sits on the
coaster.  A few millimetres of marker noise are added.  Run from the repository:

    python examples/make_example.py
"""

from pathlib import Path

import numpy as np

from imitrec.files import dumps, save_demonstrations, scene_to_dict, write_atomic
from imitrec.poses import compose, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene

HERE = Path(__file__).parent
TABLE = -0.25  # table height in the torso frame, metres
GRASP = pose_from_xyz_yaw([0.0, 0.0, -0.07])  # the cup in the gripper frame
ENTITIES = {
    "gripper": Entity("gripper", "end_effector"),
    "cup": Entity("cup", "object", {"color": "red", "category": "cup"}),
    "coaster": Entity("coaster", "object", {"category": "coaster"}),
}


def noisy(pose, rng, sigma=0.002):
    out = pose.copy()
    out[..., :3] += rng.normal(0.0, sigma, out[..., :3].shape)
    return out


def demonstration(name, rng):
    coaster = pose_from_xyz_yaw(
        [rng.uniform(0.55, 0.75), rng.uniform(-0.2, 0.2), TABLE + 0.0025], rng.uniform(-0.3, 0.3)
    )
    start_yaw, goal_yaw = rng.uniform(-0.5, 0.5), rng.normal(0.0, 0.1)
    start = [rng.uniform(0.4, 0.6), rng.uniform(-0.3, 0.3), TABLE + rng.uniform(0.2, 0.3)]
    # the cup's bottom (5 cm below its centre) on the coaster's top
    cup_goal = coaster[:3] + [0.0, 0.0, 0.0025 + 0.05]
    goal = cup_goal + [0.0, 0.0, 0.07]
    s = np.linspace(0.0, 1.0, 30)
    blend = (s**3 * (10 - 15 * s + 6 * s**2))[:, None]
    gripper = pose_from_xyz_yaw(
        (1 - blend) * np.asarray(start) + blend * goal,
        (1 - blend[:, 0]) * start_yaw + blend[:, 0] * goal_yaw,
    )
    cup = compose(gripper, GRASP)
    poses = {
        "gripper": gripper,
        "cup": noisy(cup, rng),
        "coaster": noisy(np.repeat(coaster[None], len(s), axis=0), rng),
    }
    return Demonstration(name, s * 3.0, poses)


def main():
    rng = np.random.default_rng(7)
    demos = [demonstration(f"demo-{i + 1:02d}", rng) for i in range(6)]
    save_demonstrations(
        DemonstrationSet("place_cup_on_coaster", "torso", ENTITIES, demos),
        HERE / "place_cup_on_coaster.json",
    )
    gripper = pose_from_xyz_yaw([0.45, 0.25, TABLE + 0.3], 0.4)
    scene = Scene(
        "torso",
        {
            "gripper": gripper,
            "cup": compose(gripper, GRASP),
            "coaster": pose_from_xyz_yaw([0.80, -0.30, TABLE + 0.0025], 1.2),
        },
    )
    write_atomic(HERE / "scene.json", dumps(scene_to_dict(scene)) + "\n")


if __name__ == "__main__":
    main()
