"""Small HDF5 files in robomimic's layout and robosuite recordings, with their truth.

A tabletop of a fixed, tilted ``base`` carrying an arm (three slide joints and a
yaw hinge) with a two-finger slide gripper, and a ``cube`` on a free joint.  Every
pose is known in closed form (:class:`Truth`), independently of MuJoCo, so the
importer's poses -- from observation keys or by MuJoCo's forward kinematics from
the states -- are checked against it.  The cube's mesh file does not exist.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from scipy.spatial.transform import Rotation

from imitrec.poses import compose, matrix_from_pose

BASE = np.array([0.1, -0.2, 0.3, *Rotation.from_euler("xyz", [0.1, -0.05, 0.3]).as_quat()])
ARM_OFFSET = np.array([0.0, 0.0, 0.1])  # the arm body in the base at zero joints
SITE = np.array([0.0, 0.01, -0.05, *Rotation.from_euler("y", 0.2).as_quat()])  # grip site
FINGER_Y = 0.01  # each finger's tip sits this far off the arm's axis at zero joints
TIP_Z = -0.07

XML = f"""
<mujoco model="tabletop">
  <asset><mesh name="cube_mesh" file="/nonexistent/meshes/cube.stl"/></asset>
  <worldbody>
    <body name="base" pos="{" ".join(map(str, BASE[:3]))}"
          quat="{BASE[6]} {BASE[3]} {BASE[4]} {BASE[5]}">
      <geom type="box" size=".05 .05 .01"/>
      <body name="arm" pos="{" ".join(map(str, ARM_OFFSET))}">
        <joint name="arm_x" type="slide" axis="1 0 0"/>
        <joint name="arm_y" type="slide" axis="0 1 0"/>
        <joint name="arm_z" type="slide" axis="0 0 1"/>
        <joint name="arm_yaw" type="hinge" axis="0 0 1"/>
        <geom type="box" size=".02 .02 .02"/>
        <site name="grip_site" pos="{" ".join(map(str, SITE[:3]))}"
              quat="{SITE[6]} {SITE[3]} {SITE[4]} {SITE[5]}"/>
        <body name="left_finger" pos="0 {FINGER_Y} -0.05">
          <joint name="finger_left" type="slide" axis="0 1 0"/>
          <geom type="box" size=".005 .005 .02"/>
          <site name="left_tip" pos="0 0 -0.02"/>
        </body>
        <body name="right_finger" pos="0 {-FINGER_Y} -0.05">
          <joint name="finger_right" type="slide" axis="0 1 0"/>
          <geom type="box" size=".005 .005 .02"/>
          <site name="right_tip" pos="0 0 -0.02"/>
        </body>
      </body>
    </body>
    <body name="cube" pos="0.5 0 0.02">
      <freejoint name="cube_joint"/>
      <geom type="mesh" mesh="cube_mesh"/>
    </body>
  </worldbody>
</mujoco>
"""
NQ, NV = 3 + 1 + 2 + 7, 3 + 1 + 2 + 6


def _pose(position, quat) -> np.ndarray:
    return np.concatenate([np.asarray(position, float), np.asarray(quat, float)], axis=-1)


@dataclass
class Truth:
    """One demonstration: joint trajectories and every pose they imply, ``T`` steps of ``dt``.

    The arm and the cube move at constant (linear and angular) velocity, so a
    pose between two steps is their linear and spherical interpolation.
    """

    arm: np.ndarray  # (T, 4): x, y, z slides, yaw
    gap: np.ndarray  # (T,): finger opening; left at +gap/2, right at -gap/2
    cube: np.ndarray  # (T, 7) in the world
    dt: float
    clock: np.ndarray | None = None  # (T,): the time column, if not k * dt (jitter)

    @property
    def steps(self) -> int:
        return len(self.gap)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.steps) * self.dt if self.clock is None else self.clock

    def arm_pose(self) -> np.ndarray:
        local = _pose(
            ARM_OFFSET + self.arm[:, :3], Rotation.from_euler("z", self.arm[:, 3:4]).as_quat()
        )
        return compose(np.broadcast_to(BASE, local.shape), local)

    def site(self) -> np.ndarray:
        arm = self.arm_pose()
        return compose(arm, np.broadcast_to(SITE, arm.shape))

    def qpos(self) -> np.ndarray:
        cube_wxyz = np.roll(self.cube[:, 3:], 1, axis=1)
        fingers = np.stack([self.gap / 2, -self.gap / 2], axis=1)
        return np.concatenate([self.arm, fingers, self.cube[:, :3], cube_wxyz], axis=1)

    def states(self) -> np.ndarray:
        qvel = np.zeros((self.steps, NV))
        return np.concatenate([self.times[:, None], self.qpos(), qvel], axis=1)


def demonstration(rng: np.random.Generator, steps: int = 40, dt: float = 0.05, still=0) -> Truth:
    """A random reach with the gripper closing; ``still`` steps of rest at both ends."""
    moving = steps - 2 * still
    s = np.concatenate([np.zeros(still), np.linspace(0, 1, moving), np.ones(still)])
    arm0 = rng.uniform([-0.1, -0.1, -0.05, -1.0], [0.1, 0.1, 0.05, 1.0])
    arm1 = rng.uniform([0.2, -0.2, -0.15, -1.0], [0.4, 0.2, -0.05, 1.0])
    arm = arm0 + np.outer(s, arm1 - arm0)
    gap = 0.08 - 0.06 * s
    cube0 = rng.uniform([0.4, -0.2, 0.02], [0.6, 0.2, 0.02])
    cube1 = cube0 + rng.uniform(-0.1, 0.1, 3)
    start = Rotation.from_euler("xyz", rng.uniform(-1, 1, 3))
    spin = rng.uniform(-1, 1, 3)
    rotation = start * Rotation.from_rotvec(np.outer(s, spin))
    cube = _pose(cube0 + np.outer(s, cube1 - cube0), rotation.as_quat())
    return Truth(arm, gap, cube, dt)


def write(
    path: Path,
    truths: list[Truth],
    *,
    obs: bool = True,
    states: bool = True,
    model: str | None = "attribute",
    control_freq: float | None = 20.0,
    masks: dict[str, list[str]] | None = None,
    env_key: str = "env_args",
) -> Path:
    """A robomimic-layout file of ``truths`` (``demo_0``, ``demo_1``, ...).

    ``obs``: observation keys (``robot0_eef_pos``/``quat`` of the grip site, xyzw;
    ``object`` = cube position, cube quaternion xyzw, 3 more numbers; ``cube_wxyz``;
    ``robot0_gripper_qpos``; ``robot0_base_pos``/``quat``; the cube as a matrix in
    ``datagen_info/object_poses/cube``).  ``states`` with the model as the
    ``model_file`` attribute (``model="attribute"``), a file of ``models/``
    (``"folder"``), or none.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as file:
        data = file.create_group("data")
        if control_freq is not None:
            data.attrs[env_key] = json.dumps(
                {"env_name": "Tabletop", "env_kwargs": {"control_freq": control_freq}}
            )
        else:
            data.attrs[env_key] = json.dumps({"env_name": "Tabletop"})
        for index, truth in enumerate(truths):
            group = data.create_group(f"demo_{index}")
            group.attrs["num_samples"] = truth.steps
            group.create_dataset("actions", data=np.zeros((truth.steps, 7)))
            if states:
                group.create_dataset("states", data=truth.states())
            if model == "attribute":
                group.attrs["model_file"] = XML
            elif model == "folder":
                folder = path.parent / "models"
                folder.mkdir(exist_ok=True)
                (folder / f"model_{index}.xml").write_text(XML)
                group.attrs["model_file"] = f"model_{index}.xml"
            if obs:
                site = truth.site()
                o = group.create_group("obs")
                o.create_dataset("robot0_eef_pos", data=site[:, :3])
                o.create_dataset("robot0_eef_quat", data=site[:, 3:])
                extra = np.ones((truth.steps, 3))
                o.create_dataset("object", data=np.concatenate([truth.cube, extra], axis=1))
                o.create_dataset("cube_wxyz", data=np.roll(truth.cube[:, 3:], 1, axis=1))
                fingers = np.stack([truth.gap / 2, -truth.gap / 2], axis=1)
                o.create_dataset("robot0_gripper_qpos", data=fingers)
                o.create_dataset("robot0_base_pos", data=np.tile(BASE[:3], (truth.steps, 1)))
                o.create_dataset("robot0_base_quat", data=np.tile(BASE[3:], (truth.steps, 1)))
                poses = group.create_group("datagen_info/object_poses")
                poses.create_dataset("cube", data=matrix_from_pose(truth.cube))
        if masks:
            mask = file.create_group("mask")
            for name, demos in masks.items():
                mask.create_dataset(name, data=np.array([d.encode() for d in demos]))
    return path
