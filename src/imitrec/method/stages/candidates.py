"""Stage 2, the candidate space: templates instantiated, filtered, recommended (Eq. 9).

Every template of the library is instantiated with every binding of its roles
(:func:`~imitrec.method.templates.instantiate_all`); a list of filters then removes
candidates or features that cannot mean what they say (:data:`FILTERS`, in order); the
experts rate what is left (Eq. 9) and ``Theta`` is what some expert recommends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ...errors import InputError
from ...poses import relative_pose
from ...scene import DemonstrationSet
from ..experts import ExpertContext, rating_matrix
from ..features import TILT_FUNCTIONS
from ..library import Library
from ..round_objects import without_headings
from ..templates import Candidate, CandidateArrays, instantiate_all
from .preprocessing import Prepared

#: The filters of the candidate space, by name: each takes the candidates, the
#: preprocessed demonstrations and the objects grasped at the end and released at the
#: start (:class:`Contacts`), and returns the candidates left.
#: ``distinct objects``: roles take distinct objects in every demonstration, a free role
#: never a held one (where roles are bound by rules); ``unobserved headings``: no yaw
#: features of entities whose orientation never changes (``drop_unobserved_yaw``);
#: ``tilt``: roll and pitch wherever a candidate sees yaw (``tilt``); ``round headings``:
#: no heading features of round objects (always); ``grasped frame``: an action ending with
#: a grasp keeps the gripper's candidates in the grasped object's frame (``grasped_frame``);
#: ``released frame``: an action starting with a release keeps them in the released
#: object's frame unless the ends agree far better in another (``released_frame``).
FILTERS: dict[str, Callable[[CandidateArrays, Prepared, Contacts], CandidateArrays]] = {
    "distinct objects": lambda a, p, c: a.take(distinct_objects(a, p)) if p.roles.rules else a,
    "unobserved headings": lambda a, p, c: without_unobserved_yaw(a, p.demonstrations),
    "tilt": lambda a, p, c: with_tilt(a),
    "round headings": lambda a, p, c: without_headings(a, p.round),
    "grasped frame": lambda a, p, c: in_grasped_frames(a, c.grasped) if c.grasped else a,
    "released frame": lambda a, p, c: (
        in_released_frames(a, c.released, p.demonstrations) if c.released else a
    ),
}


@dataclass(frozen=True)
class Contacts:
    """What the task layer knows of an action's contacts (both empty for a single motion).

    Attributes
    ----------
    grasped : dict of str to str
        End effector -> the object it closes on at the end
        (:attr:`~imitrec.scene.DemonstrationSet.grasped`).
    released : dict of str to str
        End effector -> the object it let go of at the start
        (:attr:`~imitrec.scene.DemonstrationSet.released`).
    """

    grasped: dict
    released: dict


@dataclass(frozen=True)
class CandidateSet:
    """The result of the candidate space.

    Attributes
    ----------
    arrays : CandidateArrays
        Every candidate left by the filters (row ``c`` is ``all[c]``, whose ``row`` is ``c``).
    all : list of Candidate
    expert_names : list of str
    rating_matrix : ndarray of bool, shape (len(all), len(expert_names))
        Eq. (9).
    theta : list of Candidate
        ``Theta``: the recommended candidates.
    experts : list of list of str
        Per candidate of ``Theta``, the experts that recommend it.
    """

    arrays: CandidateArrays
    all: list
    expert_names: list
    rating_matrix: np.ndarray
    theta: list
    experts: list

    def theta_arrays(self) -> CandidateArrays:
        """``Theta`` as rows of :attr:`arrays`, in its order."""
        return self.arrays.take(np.array([c.row for c in self.theta], dtype=int))

    def with_candidate(self, candidate: Candidate, expert: str) -> CandidateSet:
        """The same with ``candidate`` in ``Theta`` (last, recommended by ``expert``) if it is
        not there yet."""
        if candidate in self.theta:
            return self
        return replace(self, theta=[*self.theta, candidate], experts=[*self.experts, [expert]])


@dataclass(frozen=True)
class CandidateSpace:
    """Stage 2's settings: the library and the filters, in order (the options
    ``library``, ``drop_unobserved_yaw``, ``tilt``, ``grasped_frame``,
    ``released_frame``)."""

    library: Library
    filters: tuple[str, ...]

    @classmethod
    def of(
        cls,
        library: Library | None,
        drop_unobserved_yaw: bool,
        tilt: bool,
        grasped_frame: bool,
        released_frame: bool = False,
    ) -> CandidateSpace:
        chosen = {"unobserved headings": drop_unobserved_yaw, "tilt": tilt}
        chosen |= {"grasped frame": grasped_frame, "released frame": released_frame}
        filters = tuple(name for name in FILTERS if chosen.get(name, True))
        return cls(library or Library.default(), filters)

    def fit(self, prepared: Prepared, grasped: dict, released: dict | None = None) -> CandidateSet:
        """The candidates for ``prepared`` (``grasped``: gripper -> the object its action
        ends closing on, :attr:`~imitrec.scene.DemonstrationSet.grasped`; ``released``:
        gripper -> the object it starts letting go of,
        :attr:`~imitrec.scene.DemonstrationSet.released`)."""
        contacts = Contacts(grasped, released or {})
        demos = prepared.demonstrations
        end_effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        arrays = instantiate_all(
            list(self.library.templates), end_effectors, objects, prepared.held, demos.frame
        )
        for name in self.filters:
            arrays = FILTERS[name](arrays, prepared, contacts)
        everything = arrays.candidates()
        names = [e.name for e in self.library.experts]
        ratings = rating_matrix(
            arrays, list(self.library.experts), ExpertContext(demos, prepared.held)
        )
        recommended = ratings.any(axis=1)
        theta = [c for c, r in zip(everything, recommended, strict=True) if r]
        if not theta:
            raise InputError(
                demos.source, "", "no expert recommends any template for these demonstrations"
            )
        experts = [
            [name for name, r in zip(names, row, strict=True) if r]
            for row in ratings[recommended].tolist()
        ]
        return CandidateSet(arrays, everything, names, ratings, theta, experts)


def distinct_objects(candidates: CandidateArrays, prepared: Prepared) -> np.ndarray:
    """Per candidate ``(N,)``: its roles take distinct objects in every demonstration,
    and a free role never an object held in some demonstration."""
    n = len(prepared.demonstrations.demonstrations)
    roles_of = prepared.roles
    names = candidates.index.entity_names
    # every entity's object in every demonstration (a rule's choice, or itself), numbered
    code: dict = {}
    taken = np.array(
        [
            [code.setdefault(o, len(code)) for o in roles_of.objects.get(name, [name] * n)]
            for name in names
        ]
    ).reshape(len(names), n)
    held = np.array([name in roles_of.held_objects for name in names], dtype=bool)
    keep = np.ones(len(candidates), dtype=bool)
    for k, template in enumerate(candidates.templates):
        rows = np.flatnonzero(candidates.template == k)
        roles = [
            (r, role) for r, role in enumerate(template.roles) if role not in ("gripper", "robot")
        ]
        bound = candidates.roles[rows][:, [r for r, _ in roles]]  # (n_k, R')
        free = np.array([role != "held" for _, role in roles], dtype=bool)
        ok = ~(held[bound] & free).any(axis=1)
        objects = taken[bound]  # (n_k, R', D)
        for a in range(len(roles)):
            for b in range(a):
                ok &= ~(objects[:, a] == objects[:, b]).any(axis=1)
        keep[rows] = ok
    return keep


def without_unobserved_yaw(candidates: CandidateArrays, demos: DemonstrationSet) -> CandidateArrays:
    """The candidates without yaw features of entities whose orientation never changes."""
    frozen = set()
    for name in demos.entities:
        quats = [d.poses[name][:, 3:] for d in demos.demonstrations if name in d.poses]
        quats = np.concatenate(quats) if quats else np.empty((0, 4))
        quats = quats[~np.isnan(quats).any(axis=1)]
        if len(quats) > 1 and np.ptp(quats, axis=0).max() < 1e-12:
            frozen.add(name)
    if not frozen:
        return candidates
    drop = candidates.dropping(("yaw",), sorted(frozen))
    return candidates.with_features(candidates.features, candidates.present & ~drop)


def with_tilt(candidates: CandidateArrays) -> CandidateArrays:
    """The candidates with the tilt of every pose they see (the ``tilt`` option).

    Wherever a candidate has ``yaw(A|B)``, it gains ``roll(A|B)`` and ``pitch(A|B)``
    (:data:`~imitrec.method.features.TILT_FUNCTIONS`), so that its features see ``A``'s
    whole orientation in ``B``'s frame: pouring, a tilted placing and an upright carry
    differ there, and not in ``x, y, z, yaw``.  They come after its own features, in
    the order of its yaws (roll, then pitch), each once.
    """
    index = candidates.index
    features, present = candidates.features, candidates.present
    function, entity, reference = index.parts(features)
    yaw = present & (function == index.function["yaw"])  # (N, W)
    tilts = [index.function[name] for name in TILT_FUNCTIONS]
    # every yaw's tilts in order (N, W * 2): column j's roll, then its pitch
    added = index.ids(np.array(tilts), entity[..., None], reference[..., None])
    added = added.reshape(len(features), -1)
    wanted = np.repeat(yaw, len(tilts), axis=1)
    # ... each unless the candidate has it already, or an earlier yaw's tilt is it
    wanted &= ~((added[:, :, None] == features[:, None, :]) & present[:, None, :]).any(axis=2)
    earlier = np.tri(added.shape[1], k=-1, dtype=bool)  # [k, k'] = k' < k
    same = (added[:, :, None] == added[:, None, :]) & wanted[:, None, :] & earlier
    wanted &= ~same.any(axis=2)
    return candidates.with_features(
        np.concatenate([features, added], axis=1), np.concatenate([present, wanted], axis=1)
    )


def added_tilts(candidates: CandidateArrays) -> np.ndarray:
    """Where the candidates' features ``(N, W)`` are tilts :func:`with_tilt` added.

    A ``roll`` or ``pitch`` feature is added unless the candidate's template names a
    tilt itself (``rel_roll(held|X)`` in a template of your own): then all of its
    features are its own.
    """
    index = candidates.index
    function, _, _ = index.parts(candidates.features)
    tilts = [index.function[name] for name in TILT_FUNCTIONS if name in index.function]
    own = np.array(
        [any(spec.function in TILT_FUNCTIONS for spec in t.features) for t in candidates.templates],
        dtype=bool,
    )
    return candidates.present & np.isin(function, tilts) & ~own[candidates.template][:, None]


def in_grasped_frames(candidates: CandidateArrays, grasped: dict[str, str]) -> CandidateArrays:
    """The candidates of an action that ends with the gripper closing on an object.

    The fingers close on the object ``grasped[gripper]``: wherever it lies, the
    gripper's goal is its grasp of that object, and a goal expressed in any other
    frame (another object's, the robot's) puts the fingers where the object is not as
    soon as the two have moved apart.  For every end effector in ``grasped``, only its
    candidates whose every frame is the grasped object are kept -- all of them if it
    has none such (the object is then not an entity of the candidates, e.g. a rule
    the action's own roles do not know).  Other end effectors' candidates are kept.

    Parameters
    ----------
    candidates : CandidateArrays
    grasped : dict of str to str
        End effector -> the object it closes on at the demonstrations' end
        (:attr:`~imitrec.scene.DemonstrationSet.grasped`).
    """
    entity = candidates.index.entity
    names = candidates.index.entity_names
    target = np.array([entity.get(grasped.get(n), -2) for n in names])[candidates.gripper]
    frames = candidates.frames
    in_frame = ((frames == target[:, None]) | (frames < 0)).all(axis=1) & (target >= 0)
    restricted = np.isin(candidates.gripper, candidates.gripper[in_frame])
    return candidates.take(~restricted | in_frame)


#: A withdrawal is kept in the released object's frame unless the gripper's ends agree
#: in another frame within this share of their spread in the released object's.
RELEASED_SPREAD = 0.5


def end_spreads(demos: DemonstrationSet, end_effector: str) -> dict[str, float]:
    """Frame -> how far apart ``end_effector``'s ends lie in it: the root mean square
    distance of its last positions, expressed in that frame (the robot's, each object's
    at the same sample), from their mean over the demonstrations.  Frames not seen at
    some demonstration's end are left out."""
    names = [demos.frame, *(n for n, e in demos.entities.items() if e.kind == "object")]
    frames: dict[str, list] = {name: [] for name in names}
    for demo in demos.demonstrations:
        last = len(demo.times) - 1
        end = demo.pose_at(end_effector, last)
        frames[demos.frame].append(end[:3])
        for name in names[1:]:
            frames[name].append(relative_pose(end, demo.pose_at(name, last))[:3])
    out = {}
    for name, positions in frames.items():
        positions = np.array(positions)
        if np.isfinite(positions).all():
            deviation = positions - positions.mean(axis=0)
            out[name] = float(np.sqrt(np.mean(np.sum(deviation**2, axis=1))))
    return out


def in_released_frames(
    candidates: CandidateArrays, released: dict[str, str], demos: DemonstrationSet
) -> CandidateArrays:
    """The candidates of an action that starts with the gripper letting go of an object.

    The gripper withdraws from the object ``released[gripper]`` it has just put down:
    where the demonstrations are few (a withdrawal learnt from the 2 recordings that do
    not stop early), every relation's ends can look as predictable as the next, and
    the robot's frame, in which the gripper's heading happens to repeat, may win
    although the gripper ended 19 cm apart there and within a centimetre of each other
    above the object.  For every end effector in ``released``, only its candidates
    whose every frame is the released object are kept (:func:`in_grasped_frames`),
    unless its ends agree far better in another frame: their spread there
    (:func:`end_spreads`) below :data:`RELEASED_SPREAD` times the spread in the
    released object's frame (a return to a home pose, in the robot's).  Then, and
    where the object is not seen at every end, nothing is removed.

    Parameters
    ----------
    candidates : CandidateArrays
    released : dict of str to str
        End effector -> the object it lets go of at the demonstrations' start
        (:attr:`~imitrec.scene.DemonstrationSet.released`).
    demos : DemonstrationSet
        The (preprocessed) demonstrations.
    """
    kept = {}
    for end_effector, obj in released.items():
        spreads = end_spreads(demos, end_effector)
        if obj not in spreads:
            continue
        others = [s for name, s in spreads.items() if name != obj]
        if all(s >= RELEASED_SPREAD * spreads[obj] for s in others):
            kept[end_effector] = obj
    return in_grasped_frames(candidates, kept) if kept else candidates
