"""Small demonstration sets and scenes built in code, for the tests of the method.

Every builder takes an explicit ``numpy.random.Generator``.  Poses are ``(..., 7)``
arrays ``[x, y, z, qx, qy, qz, qw]`` in the robot frame ``torso``.

* :func:`place_on_coaster` -- the paper's first scenario: the gripper carries a cup
  (held, 7 cm below the tool frame) from a random start until the cup sits on a
  coaster lying anywhere on the table, the cup's yaw aligned with the coaster's.
  Optionally a plate that never moves (a static object).
* :func:`reaching` -- the second scenario: the gripper reaches 12 cm above a red cup
  placed anywhere, while a green and a blue cup stay at fixed places.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from imitrec.files import demonstrations_to_dict, scene_to_dict
from imitrec.poses import compose, inverse, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene

FRAME = "torso"
# Heights and the fixed objects' places sit inside bins of the default 2 cm / 10 deg
# quantisation (bins are centred on zero, so odd centimetres are bin edges).
TABLE = -0.255
#: The cup in the gripper frame.
GRASP = pose_from_xyz_yaw([0.0, 0.0, -0.07])
#: The cup's centre above the coaster's, when the cup sits on it.
CUP_ON_COASTER = pose_from_xyz_yaw([0.0, 0.0, 0.055])
#: The gripper in the red cup's frame at the end of a reach.
REACH = pose_from_xyz_yaw([0.0, 0.0, 0.12])
PLATE = pose_from_xyz_yaw([0.455, 0.305, TABLE], 0.3)
GREEN = pose_from_xyz_yaw([0.555, 0.345, TABLE], 0.0)
BLUE = pose_from_xyz_yaw([0.655, -0.345, TABLE], 0.0)


def jitter(pose: np.ndarray, rng: np.random.Generator, sigma: float) -> np.ndarray:
    """``pose`` with Gaussian noise of ``sigma`` metres on every position axis."""
    out = np.array(pose, dtype=float)
    out[..., :3] += rng.normal(0.0, sigma, out[..., :3].shape)
    return out


def straight_track(start: np.ndarray, goal: np.ndarray, samples: int) -> np.ndarray:
    """A minimum-jerk straight path ``(samples, 7)`` from ``start`` to ``goal`` (yaw only)."""
    s = np.linspace(0.0, 1.0, samples)
    blend = s**3 * (10 - 15 * s + 6 * s**2)
    yaw0 = Rotation.from_quat(start[3:]).as_euler("ZYX")[0]
    yaw1 = Rotation.from_quat(goal[3:]).as_euler("ZYX")[0]
    turn = (yaw1 - yaw0 + np.pi) % (2 * np.pi) - np.pi
    xyz = (1 - blend)[:, None] * start[:3] + blend[:, None] * goal[:3]
    return pose_from_xyz_yaw(xyz, yaw0 + blend * turn)


def random_gripper_start(rng: np.random.Generator) -> np.ndarray:
    return pose_from_xyz_yaw(
        [rng.uniform(0.35, 0.6), rng.uniform(-0.35, 0.35), TABLE + rng.uniform(0.2, 0.35)],
        rng.uniform(-0.6, 0.6),
    )


def random_table_pose(rng: np.random.Generator) -> np.ndarray:
    return pose_from_xyz_yaw(
        [rng.uniform(0.5, 0.8), rng.uniform(-0.3, 0.3), TABLE], rng.uniform(-np.pi, np.pi)
    )


def place_entities(with_plate: bool = False) -> dict[str, Entity]:
    entities = {
        "gripper": Entity("gripper", "end_effector"),
        "cup": Entity("cup", "object", {"color": "red", "category": "cup"}),
        "coaster": Entity("coaster", "object", {"category": "coaster"}),
    }
    if with_plate:
        entities["plate"] = Entity("plate", "object", {"category": "plate"})
    return entities


def place_on_coaster(
    rng: np.random.Generator,
    n: int = 8,
    samples: int = 8,
    with_plate: bool = False,
    noise: float = 0.0005,
) -> DemonstrationSet:
    """Demonstrations of placing the held cup on the coaster."""
    demos = []
    for d in range(n):
        coaster = random_table_pose(rng)
        cup_goal = compose(coaster, CUP_ON_COASTER)
        gripper = straight_track(
            random_gripper_start(rng), compose(cup_goal, inverse(GRASP)), samples
        )
        poses = {
            "gripper": gripper,
            "cup": jitter(compose(gripper, GRASP), rng, noise),
            "coaster": jitter(np.repeat(coaster[None], samples, axis=0), rng, noise),
        }
        if with_plate:
            poses["plate"] = jitter(np.repeat(PLATE[None], samples, axis=0), rng, noise)
        demos.append(Demonstration(f"demo-{d + 1:02d}", np.linspace(0.0, 3.0, samples), poses))
    return DemonstrationSet("place_cup_on_coaster", FRAME, place_entities(with_plate), demos)


def place_scene(rng: np.random.Generator, with_plate: bool = False) -> Scene:
    """A new start state of the placing action: gripper (holding the cup) and coaster anywhere."""
    gripper = random_gripper_start(rng)
    poses = {
        "gripper": gripper,
        "cup": compose(gripper, GRASP),
        "coaster": random_table_pose(rng),
    }
    if with_plate:
        poses["plate"] = PLATE.copy()
    return Scene(FRAME, poses)


def reaching_entities() -> dict[str, Entity]:
    return {
        "gripper": Entity("gripper", "end_effector"),
        "red": Entity("red", "object", {"color": "red", "category": "cup"}),
        "green": Entity("green", "object", {"color": "green", "category": "cup"}),
        "blue": Entity("blue", "object", {"color": "blue", "category": "cup"}),
    }


def reaching(
    rng: np.random.Generator, n: int = 8, samples: int = 8, noise: float = 0.0005
) -> DemonstrationSet:
    """Demonstrations of reaching for the red cup; the green and blue cups never move."""
    demos = []
    for d in range(n):
        red = random_table_pose(rng)
        gripper = straight_track(random_gripper_start(rng), compose(red, REACH), samples)
        still = np.ones((samples, 1))
        poses = {
            "gripper": gripper,
            "red": jitter(still * red, rng, noise),
            "green": jitter(still * GREEN, rng, noise),
            "blue": jitter(still * BLUE, rng, noise),
        }
        demos.append(Demonstration(f"reach-{d + 1:02d}", np.linspace(0.0, 2.0, samples), poses))
    return DemonstrationSet("reach_for_red_cup", FRAME, reaching_entities(), demos)


def reaching_scene(rng: np.random.Generator) -> Scene:
    """A new start state of the reaching action: gripper and all cups anywhere."""
    return Scene(
        FRAME,
        {
            "gripper": random_gripper_start(rng),
            "red": random_table_pose(rng),
            "green": random_table_pose(rng),
            "blue": random_table_pose(rng),
        },
    )


# ------------------------------------------------------------------- transformations


def random_yaw_motion(rng: np.random.Generator) -> np.ndarray:
    """A rigid motion ``(7,)``: a rotation about z and a translation."""
    return pose_from_xyz_yaw(rng.uniform(-1.0, 1.0, 3), rng.uniform(-np.pi, np.pi))


def random_motion(rng: np.random.Generator) -> np.ndarray:
    """A rigid motion ``(7,)`` with a general 3-D rotation."""
    quat = Rotation.random(rng=rng).as_quat()
    return np.concatenate([rng.uniform(-1.0, 1.0, 3), quat])


def moved_demonstrations(demos: DemonstrationSet, motion: np.ndarray) -> DemonstrationSet:
    """Every pose of ``demos`` carried by the rigid motion ``motion`` (``M T``)."""
    out = []
    for demo in demos.demonstrations:
        poses = {name: compose(motion[None], track) for name, track in demo.poses.items()}
        out.append(Demonstration(demo.name, demo.times.copy(), poses))
    return DemonstrationSet(demos.action, demos.frame, dict(demos.entities), out, demos.source)


def moved_scene(scene: Scene, motion: np.ndarray) -> Scene:
    poses = {name: compose(motion, pose) for name, pose in scene.poses.items()}
    return Scene(scene.frame, poses, dict(scene.entities), scene.source, scene.where)


def renamed_demonstrations(demos: DemonstrationSet, names: dict[str, str]) -> DemonstrationSet:
    """``demos`` with entities (and the frame) renamed by ``names``; order kept."""

    def rename(name: str) -> str:
        return names.get(name, name)

    entities = {
        rename(n): Entity(rename(n), e.kind, dict(e.properties)) for n, e in demos.entities.items()
    }
    out = [
        Demonstration(d.name, d.times.copy(), {rename(n): t.copy() for n, t in d.poses.items()})
        for d in demos.demonstrations
    ]
    return DemonstrationSet(demos.action, rename(demos.frame), entities, out, demos.source)


def renamed_scene(scene: Scene, names: dict[str, str]) -> Scene:
    poses = {names.get(n, n): p.copy() for n, p in scene.poses.items()}
    return Scene(names.get(scene.frame, scene.frame), poses, {}, scene.source, scene.where)


def reordered_demonstrations(demos: DemonstrationSet, order) -> DemonstrationSet:
    return DemonstrationSet(
        demos.action,
        demos.frame,
        dict(demos.entities),
        [demos.demonstrations[i] for i in order],
        demos.source,
    )


# ------------------------------------------------------------------------- files


def write_demonstrations(path: Path, demos: DemonstrationSet) -> Path:
    path.write_text(json.dumps(demonstrations_to_dict(demos), indent=1), encoding="utf-8")
    return path


def write_scene(path: Path, scene: Scene) -> Path:
    path.write_text(json.dumps(scene_to_dict(scene), indent=1), encoding="utf-8")
    return path
