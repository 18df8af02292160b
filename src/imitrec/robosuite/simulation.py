"""One robosuite environment as imitrec sees it: its scene, its gripper and one control step.

The environment is made as robosuite's collect script makes it for a person at the
keyboard: the robot's default ``BASIC`` composite controller, whose arm is
``OSC_POSE`` with delta inputs in the robot's base frame (at most 5 cm and 0.5 rad a
step at input 1), the gripper's ``GRIP`` command (-1 opens, +1 closes), 20 control
steps a second, object observations only (no cameras).  The scene is read with the
same names as a recording is imported (:func:`~imitrec.recordings.robosuite_files.find_layout`):
the grip site and every task object in the base frame, the opening as the distance
between the fingers' bodies.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..poses import relative_pose
from ..recordings.robosuite_files import (
    ENVIRONMENTS,
    FRAME,
    GRIPPER,
    GRIPPER_PROPERTIES,
    Layout,
    find_layout,
)
from ..scene import Entity, Scene
from . import require

#: control steps a second (robosuite's default).
CONTROL_FREQ = 20

#: the most the OSC_POSE arm moves in one step at input 1: metres, radians (its output_max).
MAX_STEP = (0.05, 0.5)

#: the robots imitrec runs (robosuite's own recordings use both).
ROBOTS = ("Panda", "Sawyer")


def make_env(
    environment: str,
    robot: str = "Panda",
    seed: int = 0,
    *,
    camera: bool = False,
    horizon: int = 2000,
    source: str = "imitrec robosuite",
):
    """A robosuite environment, reset by the caller; :class:`InputError` for a bad name.

    Parameters
    ----------
    environment : str
        A key of :data:`~imitrec.recordings.robosuite_files.ENVIRONMENTS`.
    robot : {"Panda", "Sawyer"}
    seed : int
        robosuite's seed: the sequence of start states its resets draw.
    camera : bool
        An offscreen renderer for pictures (``env.sim.render``).
    """
    suite = require(source)
    if environment not in ENVIRONMENTS:
        known = ", ".join(ENVIRONMENTS)
        raise InputError(source, "ENV", f"unknown environment {environment!r} (known: {known})")
    if robot not in ROBOTS:
        raise InputError(source, "--robot", f"unknown robot {robot!r} (known: {', '.join(ROBOTS)})")
    from robosuite.controllers import load_composite_controller_config

    config = load_composite_controller_config(controller="BASIC", robot=robot)
    return suite.make(
        environment,
        robots=robot,
        controller_configs=config,
        has_renderer=False,
        has_offscreen_renderer=camera,
        use_camera_obs=False,
        use_object_obs=True,
        reward_shaping=False,
        control_freq=CONTROL_FREQ,
        horizon=horizon,
        ignore_done=True,
        hard_reset=False,
        seed=seed,
    )


def env_layout(env) -> Layout:
    """The :class:`Layout` of a live environment (the names an imported file has)."""
    model = env.sim.model
    bodies = {model.body_id2name(i) for i in range(model.nbody)}
    sites = {model.site_id2name(i) for i in range(model.nsite)}
    name = type(env).__name__
    return find_layout(name, bodies.__contains__, sites.__contains__, "robosuite", name)


class View:
    """Poses of a live environment's frames, in the robot's base frame.

    Parameters
    ----------
    env : robosuite environment
    layout : Layout, optional
        Default: :func:`env_layout`.
    """

    def __init__(self, env, layout: Layout | None = None):
        self.env = env
        self.layout = layout or env_layout(env)
        model = env.sim.model
        self.base = model.body_name2id(self.layout.base)
        self.site = model.site_name2id(self.layout.grip_site)
        self.fingers = [model.body_name2id(n) for n in self.layout.fingers]
        self.objects = {e: model.body_name2id(b) for e, b in self.layout.objects.items()}

    def _body(self, index: int) -> np.ndarray:
        data = self.env.sim.data
        return np.concatenate([data.body_xpos[index], np.roll(data.body_xquat[index], -1)])

    def _in_base(self, pose: np.ndarray) -> np.ndarray:
        return relative_pose(pose, self._body(self.base))

    def gripper(self) -> np.ndarray:
        """The grip site's pose ``(7,)`` ``[x, y, z, qx, qy, qz, qw]`` in the base frame."""
        data = self.env.sim.data
        quat = Rotation.from_matrix(data.site_xmat[self.site].reshape(3, 3)).as_quat()
        return self._in_base(np.concatenate([data.site_xpos[self.site], quat]))

    def object(self, entity: str) -> np.ndarray:
        """An object's pose ``(7,)`` in the base frame."""
        return self._in_base(self._body(self.objects[entity]))

    def opening(self) -> float:
        """The distance between the fingers' bodies, metres."""
        xpos = self.env.sim.data.body_xpos
        return float(np.linalg.norm(xpos[self.fingers[0]] - xpos[self.fingers[1]]))

    def scene(self, source: str = "robosuite") -> Scene:
        """The scene as the simulator has it now: poses in the base frame and the opening."""
        poses = {GRIPPER: self.gripper()}
        poses.update({e: self.object(e) for e in self.objects})
        entities = {GRIPPER: Entity(GRIPPER, "end_effector", dict(GRIPPER_PROPERTIES))}
        for obj in ENVIRONMENTS[self.layout.environment]:
            entities[obj.entity] = Entity(obj.entity, "object", dict(obj.properties))
        return Scene(FRAME, poses, entities, source, "", {GRIPPER: self.opening()})


def servo_action(
    current: np.ndarray, target: np.ndarray, grip: float, gain: float = 1.0
) -> np.ndarray:
    """The OSC_POSE action ``(7,)`` that moves the gripper from ``current`` to ``target``.

    Parameters
    ----------
    current, target : ndarray, shape (7,)
        Poses in the base frame (the controller's input frame).
    grip : float
        The gripper's command: -1 opens, +1 closes.
    gain : float
        Fraction of the error commanded in this step.

    Returns
    -------
    ndarray, shape (7,)
        ``[dx, dy, dz, ax, ay, az, grip] / MAX_STEP``, clipped to [-1, 1]: the position
        error and the rotation vector of ``R_target R_current^T`` (the controller composes
        a delta rotation on the left).
    """
    position = (target[:3] - current[:3]) * gain / MAX_STEP[0]
    turn = Rotation.from_quat(target[3:]) * Rotation.from_quat(current[3:]).inv()
    rotation = turn.as_rotvec() * gain / MAX_STEP[1]
    action = np.concatenate([position, rotation, [grip]])
    return np.clip(action, -1.0, 1.0)


def success(env) -> bool:
    """robosuite's own judgement of the task (``env._check_success()``)."""
    return bool(env._check_success())


def grasping(env, body: str) -> bool:
    """robosuite's own grasp check (``env._check_grasp``) of the gripper on the object whose
    root body is ``body``; False for a body that is no task object (a bin, a peg)."""
    for obj in _mujoco_objects(env):
        if obj.root_body == body:
            return bool(env._check_grasp(gripper=env.robots[0].gripper, object_geoms=obj))
    return False


def _mujoco_objects(env):
    found = []
    for name in ("cube", "cubeA", "cubeB", "objects", "nuts"):
        value = getattr(env, name, None)
        if value is None:
            continue
        found.extend(value if isinstance(value, list | tuple) else [value])
    return found
