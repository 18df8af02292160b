"""robosuite's recordings without a map: the robot, the gripper and the objects of each task.

A ``demo.hdf5`` written by robosuite's ``gather_demonstrations_as_hdf5`` (0.3 to
1.5) names its environment in ``data``'s attributes (``env``: ``SawyerLift`` in
0.3, ``Lift`` since 1.0; ``env_info``: JSON with ``env_name`` and ``robots``) and
keeps each demonstration's MuJoCo model.  For the environments of
:data:`ENVIRONMENTS` that is enough to know, with no map, where everything is:

* the **frame**: the robot's base body (``robot0_base``; ``base`` in 0.3), every
  pose expressed in it;
* the **gripper**: the grip site (``gripper0_right_grip_site`` in 1.5,
  ``gripper0_grip_site`` in 1.0, ``grip_site`` in 0.3) and its **opening**, the
  distance between the two fingers' bodies (the Panda's ``leftfinger`` and
  ``rightfinger``, whose origins slide with the finger joints: the distance is
  ``finger_joint1 - finger_joint2``; the Sawyer's fingertip bodies);
* the task's **objects**: their bodies (``cube_main``, ``Can_main``,
  ``SquareNut_main``, the fixed ``bin2`` and pegs ...), named and described as
  :data:`ENVIRONMENTS` says.

The names are looked up in the model, newest first, so one table serves every
version and robot; :mod:`imitrec.robosuite` finds the same bodies in a live
simulation, so a scene read from robosuite and a recording imported from it agree.
Nothing here needs robosuite: the model comes from the file (:mod:`.robosuite`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from ..errors import InputError
from ..files import parse_json

#: robot names that prefix 0.3's environment names (``SawyerLift``).
ROBOTS = ("Panda", "Sawyer", "Baxter", "IIWA", "Jaco", "Kinova3", "UR5e")

#: the robot's base body, newest first.
BASE_BODIES = ("robot0_base", "base")

#: the gripper's grip site (between the fingertips), newest first.
GRIP_SITES = ("gripper0_right_grip_site", "gripper0_grip_site", "grip_site")

#: pairs of finger bodies whose distance is the opening, newest first.
FINGER_BODIES = (
    ("gripper0_right_leftfinger", "gripper0_right_rightfinger"),  # Panda, 1.5
    ("gripper0_leftfinger", "gripper0_rightfinger"),  # Panda, 1.0
    ("gripper0_right_l_finger_tip", "gripper0_right_r_finger_tip"),  # Rethink (Sawyer), 1.5
    ("gripper0_l_finger_tip", "gripper0_r_finger_tip"),  # Rethink, 1.0
    ("r_gripper_l_finger_tip", "r_gripper_r_finger_tip"),  # Rethink, 0.3
)

#: the entity name of the gripper in imported demonstrations and scenes.
GRIPPER = "gripper"

#: the name of the frame (the robot's base).
FRAME = "base"

#: the gripper's properties: robosuite's grippers (the Panda's, Rethink's) are two parallel
#: fingers that close along the grip site's x axis, the same hand turned by a half turn
#: about its z axis, the approach (:mod:`imitrec.task.symmetric_grasps`).
GRIPPER_PROPERTIES = {"symmetric_about": "z"}


@dataclass(frozen=True)
class TaskObject:
    """An object of a robosuite task as imitrec names it.

    Attributes
    ----------
    entity : str
        Its name in demonstrations and scenes.
    bodies : tuple of str
        Its body in the MuJoCo model, newest first.
    properties : dict
        Its properties (``category``; ``color`` for the cubes; ``round`` for the can,
        whose heading means nothing).
    """

    entity: str
    bodies: tuple[str, ...]
    properties: dict


def _cube(entity: str, body: str, color: str) -> TaskObject:
    return TaskObject(entity, (f"{body}_main", body), {"category": "cube", "color": color})


#: environment -> its objects (the fixed bins and pegs too: they are the goals' frames).
ENVIRONMENTS: dict[str, tuple[TaskObject, ...]] = {
    "Lift": (_cube("cube", "cube", "red"),),
    "Stack": (_cube("cubeA", "cubeA", "red"), _cube("cubeB", "cubeB", "green")),
    "PickPlaceCan": (
        # a cylinder upright on the table: its heading means nothing
        # (:mod:`imitrec.method.round_objects`)
        TaskObject("can", ("Can_main", "Can"), {"category": "can", "round": True}),
        TaskObject("bin", ("bin2",), {"category": "bin"}),
    ),
    "PickPlaceBread": (
        TaskObject("bread", ("Bread_main", "Bread"), {"category": "bread"}),
        TaskObject("bin", ("bin2",), {"category": "bin"}),
    ),
    "NutAssemblySquare": (
        TaskObject("nut", ("SquareNut_main", "SquareNut"), {"category": "square_nut"}),
        TaskObject("peg", ("peg1",), {"category": "square_peg", "symmetric_turns": 4}),
    ),
    "NutAssemblyRound": (
        TaskObject("nut", ("RoundNut_main", "RoundNut"), {"category": "round_nut"}),
        TaskObject("peg", ("peg2",), {"category": "round_peg", "symmetric_turns": "any"}),
    ),
}


@dataclass(frozen=True)
class Layout:
    """Where the frame, the gripper, its fingers and the objects are in one model.

    Attributes
    ----------
    environment : str
    base : str
        The base body.
    grip_site : str
    fingers : tuple of (str, str)
        The finger bodies whose distance is the opening.
    objects : dict of str to str
        Entity -> its body.
    """

    environment: str
    base: str
    grip_site: str
    fingers: tuple[str, str]
    objects: dict[str, str]

    def hdf5_map(self) -> dict:
        """The ``import-hdf5`` map of this layout (:mod:`.hdf5_mapping`), as a document."""
        entities: dict = {
            GRIPPER: {
                "kind": "end_effector",
                "properties": dict(GRIPPER_PROPERTIES),
                "site": self.grip_site,
                "opening": {"between": list(self.fingers)},
            }
        }
        for obj in ENVIRONMENTS[self.environment]:
            entities[obj.entity] = {
                "kind": "object",
                "body": self.objects[obj.entity],
                "properties": dict(obj.properties),
            }
        return {
            "frame": {"name": FRAME, "body": self.base},
            "action": self.environment,
            "entities": entities,
        }


def _first(candidates: Iterable[str], present: Callable[[str], bool]) -> str | None:
    return next((name for name in candidates if present(name)), None)


def find_layout(
    environment: str,
    has_body: Callable[[str], bool],
    has_site: Callable[[str], bool],
    source: str = "<model>",
    where: str = "",
) -> Layout:
    """The :class:`Layout` of ``environment`` in a model, looked up by its names.

    Parameters
    ----------
    environment : str
        A key of :data:`ENVIRONMENTS`.
    has_body, has_site : callable
        Whether the model has a body (a site) of that name.
    source, where : str
        For messages.

    Raises
    ------
    InputError
        If the environment is unknown, or the model lacks one of its bodies or sites.
    """
    if environment not in ENVIRONMENTS:
        known = ", ".join(ENVIRONMENTS)
        raise InputError(
            source,
            where,
            f"environment {environment!r} has no built-in map (known: {known}); give --map",
        )
    base = _first(BASE_BODIES, has_body)
    site = _first(GRIP_SITES, has_site)
    fingers = next((pair for pair in FINGER_BODIES if all(map(has_body, pair))), None)
    objects = {obj.entity: _first(obj.bodies, has_body) for obj in ENVIRONMENTS[environment]}
    missing = [
        what
        for what, found in [
            (f"base body ({' or '.join(BASE_BODIES)})", base),
            (f"grip site ({' or '.join(GRIP_SITES)})", site),
            ("pair of finger bodies (leftfinger and rightfinger, or l_ and r_finger_tip)", fingers),
            *[
                (f"body for the {obj.entity} ({' or '.join(obj.bodies)})", objects[obj.entity])
                for obj in ENVIRONMENTS[environment]
            ],
        ]
        if found is None
    ]
    if missing:
        raise InputError(
            source,
            where,
            f"a robosuite {environment} model, but it has no {missing[0]}: give --map",
        )
    return Layout(environment, base, site, fingers, objects)


@dataclass(frozen=True)
class RecordingInfo:
    """What a robosuite ``demo.hdf5`` says of itself.

    Attributes
    ----------
    environment : str
        Without 0.3's robot prefix (``Lift`` for ``SawyerLift``).
    robot : str
        ``Panda``, ``Sawyer``, ... or ``""`` if the file does not say.
    version : str
        robosuite's ``repository_version`` (``""`` if absent).
    """

    environment: str
    robot: str
    version: str


def _text(value) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def recording_info(attributes) -> RecordingInfo | None:
    """The :class:`RecordingInfo` of ``data``'s attributes, or None if not robosuite's.

    A file is robosuite's if ``data`` has an ``env`` attribute or an ``env_info``
    with ``env_name`` (robomimic's ``env_args`` files are converted ones: their
    observations are there and a map names them).
    """
    info: dict = {}
    if "env_info" in attributes:
        try:  # nesting and size checked (a hostile attribute is one line, exit 2)
            parsed = parse_json(_text(attributes["env_info"]), "<env_info>")
            info = parsed if isinstance(parsed, dict) else {}
        except InputError:
            info = {}
    name = info.get("env_name") or (_text(attributes["env"]) if "env" in attributes else "")
    if not isinstance(name, str) or not name:
        return None
    robots = info.get("robots", "")
    robot = robots[0] if isinstance(robots, list) and robots else robots
    robot = robot if isinstance(robot, str) else ""
    for prefix in ROBOTS:
        if name.startswith(prefix) and name[len(prefix) :] in ENVIRONMENTS:
            name, robot = name[len(prefix) :], robot or prefix
    version = _text(attributes.get("repository_version", ""))
    return RecordingInfo(name, robot, version)
