"""The MuJoCo tabletop: bodies with real sizes and masses, the model as MJCF text.

The scene is built from a scenario's entities and a test case's true state:

* the table, a 40 x 80 cm top 3 cm thick (the table area of
  :mod:`imitrec.sim.tabletop`, ``x in [0.45, 0.85]``, ``y in [-0.40, 0.40]``)
  whose upper face is at the true ``table_z``, on a mocap body so that one compiled
  model serves every table height.  The top is a box of the table's real extent
  (a MuJoCo plane would be infinite for contacts: a cup set beyond the edge would
  rest on air); what falls off lands on a floor 0.75 m below the top;
* every object present as a free body, a cylinder or a box of the sizes of
  :mod:`imitrec.sim.tabletop` (chosen by its ``category`` property) and the mass
  of :data:`MASSES`, uniform density;
* the gripper, a mocap body (the robot's position-controlled wrist): a palm and two
  fingers 5 cm long whose inner faces are 4.5 cm either side of its origin, so a
  held cup (its centre 7 cm below the origin) sits between them.  The gripper
  never collides with the object it holds (its fingers open on release); it
  collides with everything else, so a path through another object pushes it.
  The held object hangs from the gripper by a weld constraint whose relative pose
  is the true grasp.

A compiled model depends only on which objects are present and which one is held
(:func:`compiled_model` caches it by that key); the poses and the table height
are written into ``MjData`` and the mocap bodies for each trial.

Quaternions: imitrec's are ``[qx, qy, qz, qw]``; MuJoCo's ``[qw, qx, qy, qz]``
(:func:`wxyz`, :func:`xyzw`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..sim.tabletop import BLOCK, BOX, COASTER, CUP, FORK, PLATE, TABLE_X, TABLE_Y, Shape
from ..sim.tilt import BOWL, HOLDER, PEG
from ..sim.varying import BIN, SAUCER

SHAPES: dict[str, Shape] = {
    "coaster": COASTER,
    "cup": CUP,
    "plate": PLATE,
    "fork": FORK,
    "box": BOX,
    "block": BLOCK,
    "bowl": BOWL,  # a solid cylinder: the bowl's hollow is not modelled
    "peg": PEG,
    "holder": HOLDER,  # a solid box: the slanted hole is not modelled
    "saucer": SAUCER,
    "bin": BIN,
}
"""Shape of an object by its ``category`` property (sizes of :mod:`imitrec.sim.tabletop`)."""

MASSES: dict[str, float] = {
    "coaster": 0.02,  # cork, 5 cm radius, 5 mm
    "cup": 0.25,  # an empty ceramic mug
    "plate": 0.45,  # a ceramic dinner plate
    "fork": 0.04,  # steel
    "box": 0.30,  # a filled cardboard box
    "block": 0.045,  # a 4 cm wooden cube
    "bowl": 0.40,  # a ceramic bowl
    "peg": 0.03,  # a wooden dowel
    "holder": 0.50,  # a wooden block
    "saucer": 0.15,  # ceramic, 7 cm radius
    "bin": 0.40,  # a shallow bin, its floor modelled as a slab
}
"""Mass (kg) of an object by its ``category`` property."""

COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.12, 0.10),
    "green": (0.15, 0.65, 0.20),
    "blue": (0.15, 0.30, 0.85),
    "yellow": (0.95, 0.85, 0.15),
    "white": (0.95, 0.95, 0.95),
    "black": (0.10, 0.10, 0.10),
    "orange": (0.95, 0.55, 0.10),
}
CATEGORY_COLOURS: dict[str, tuple[float, float, float]] = {
    "coaster": (0.55, 0.35, 0.20),
    "plate": (0.92, 0.92, 0.88),
    "fork": (0.70, 0.70, 0.75),
    "box": (0.80, 0.65, 0.40),
}

TABLE_THICKNESS = 0.03  # m
FLOOR_BELOW_TABLE = 0.75  # m
FRICTION = (0.6, 0.005, 0.0001)  # sliding, torsional, rolling (ceramic/wood-like)
TIMESTEP = 0.002  # s

GRIPPER_GEOMS = (
    # (name, half sizes, position in the gripper frame); box geoms
    ("palm", (0.015, 0.055, 0.008), (0.0, 0.0, 0.008)),
    ("finger_left", (0.010, 0.005, 0.025), (0.0, 0.050, -0.025)),
    ("finger_right", (0.010, 0.005, 0.025), (0.0, -0.050, -0.025)),
)


def wxyz(quaternion: np.ndarray) -> np.ndarray:
    """MuJoCo's ``[qw, qx, qy, qz]`` from imitrec's ``[qx, qy, qz, qw]`` ``(..., 4)``."""
    q = np.asarray(quaternion, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def xyzw(quaternion: np.ndarray) -> np.ndarray:
    """imitrec's ``[qx, qy, qz, qw]`` from MuJoCo's ``[qw, qx, qy, qz]`` ``(..., 4)``."""
    q = np.asarray(quaternion, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


@dataclass(frozen=True)
class BodySpec:
    """One free object of the scene: its entity name, category, shape, mass and colour."""

    name: str
    category: str
    shape: Shape
    mass: float
    rgb: tuple[float, float, float]

    def geom_xml(self) -> str:
        rgba = " ".join(f"{c:.3f}" for c in self.rgb) + " 1"
        s = self.shape
        if s.radius is not None:
            size = f"{s.radius:.4f} {s.height / 2:.4f}"
            kind = "cylinder"
        else:
            size = f"{s.length / 2:.4f} {s.width / 2:.4f} {s.height / 2:.4f}"
            kind = "box"
        return (
            f'<geom name="{self.name}" type="{kind}" size="{size}" '
            f'mass="{self.mass:.4f}" rgba="{rgba}"/>'
        )


def body_spec(name: str, properties) -> BodySpec:
    """The :class:`BodySpec` of an entity from its properties (``category``, ``color``).

    Raises
    ------
    ValueError
        For an object whose category has no known shape.
    """
    category = str(properties.get("category", ""))
    if category not in SHAPES:
        known = ", ".join(SHAPES)
        raise ValueError(f"object {name!r}: no physical shape for category {category!r} ({known})")
    colour = COLOURS.get(str(properties.get("color", "")), CATEGORY_COLOURS.get(category))
    return BodySpec(name, category, SHAPES[category], MASSES[category], colour or (0.6, 0.6, 0.6))


def scene_xml(bodies: tuple[BodySpec, ...], held: str | None) -> str:
    """The MJCF document of the tabletop with ``bodies`` and, if any, ``held`` in the gripper.

    Bodies are laid out at nominal poses (the table top at ``z = 0``); every trial
    sets the true poses.
    """
    fx, fy = (TABLE_X[1] - TABLE_X[0]) / 2, (TABLE_Y[1] - TABLE_Y[0]) / 2
    cx, cy = (TABLE_X[1] + TABLE_X[0]) / 2, (TABLE_Y[1] + TABLE_Y[0]) / 2
    friction = " ".join(str(f) for f in FRICTION)
    objects = []
    for k, body in enumerate(bodies):
        z = body.shape.height / 2 + (0.3 if body.name == held else 0.0)
        objects.append(
            f'<body name="{body.name}" pos="{cx:.3f} {cy - fy + 0.1 * k:.3f} {z:.4f}">'
            f'<freejoint name="{body.name}"/>{body.geom_xml()}</body>'
        )
    gripper = "".join(
        f'<geom name="gripper_{name}" type="box" size="{" ".join(map(str, half))}" '
        f'pos="{" ".join(map(str, pos))}" rgba="0.25 0.25 0.28 1"/>'
        for name, half, pos in GRIPPER_GEOMS
    )
    held_xml = ""
    if held is not None:
        held_xml = (
            f'<contact><exclude body1="gripper" body2="{held}"/></contact>'
            f'<equality><weld name="grasp" body1="gripper" body2="{held}" '
            f'relpose="0 0 -0.07 1 0 0 0" solref="0.01 1"/></equality>'
        )
    return f"""<mujoco model="imitrec_tabletop">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast" iterations="50" ls_iterations="20">
    <flag multiccd="enable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.93 0.94 0.96"
             rgb2="0.70 0.73 0.78" width="64" height="64"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.82 0.80"
             rgb2="0.74 0.74 0.72" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="6 6"/>
    <material name="table" rgba="0.62 0.47 0.33 1"/>
  </asset>
  <default>
    <geom friction="{friction}" condim="3" solref="0.01 1"/>
  </default>
  <worldbody>
    <light name="sun" pos="0.3 0.4 1.5" dir="0.2 -0.2 -1" directional="true"
           diffuse="0.5 0.5 0.5" castshadow="false"/>
    <body name="floor" mocap="true" pos="0 0 {-FLOOR_BELOW_TABLE}">
      <geom name="floor" type="plane" size="3 3 0.1" material="floor"/>
    </body>
    <body name="table" mocap="true" pos="{cx:.3f} {cy:.3f} 0">
      <geom name="table" type="box" size="{fx:.3f} {fy:.3f} {TABLE_THICKNESS / 2}"
            pos="0 0 {-TABLE_THICKNESS / 2}" material="table"/>
    </body>
    <body name="gripper" mocap="true" pos="{cx:.3f} 0 0.3">{gripper}</body>
    {"".join(objects)}
  </worldbody>
  {held_xml}
</mujoco>
"""


@lru_cache(maxsize=32)
def compiled_model(bodies: tuple[BodySpec, ...], held: str | None):
    """The compiled ``mujoco.MjModel`` of :func:`scene_xml` (cached per process)."""
    from ._backend import import_mujoco

    return import_mujoco().MjModel.from_xml_string(scene_xml(bodies, held))
