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
from ...scene import DemonstrationSet
from ..experts import ExpertContext, rating_matrix
from ..features import TILT_FUNCTIONS
from ..library import Library
from ..round_objects import without_headings
from ..templates import Candidate, CandidateArrays, instantiate_all
from .preprocessing import Prepared

#: The filters of the candidate space, by name: each takes the candidates, the
#: preprocessed demonstrations and the grasped objects, and returns the candidates left.
#: ``distinct objects``: roles take distinct objects in every demonstration, a free role
#: never a held one (where roles are bound by rules); ``unobserved headings``: no yaw
#: features of entities whose orientation never changes (``drop_unobserved_yaw``);
#: ``tilt``: roll and pitch wherever a candidate sees yaw (``tilt``); ``round headings``:
#: no heading features of round objects (always); ``grasped frame``: an action ending with
#: a grasp keeps the gripper's candidates in the grasped object's frame (``grasped_frame``).
FILTERS: dict[str, Callable[[CandidateArrays, Prepared, dict], CandidateArrays]] = {
    "distinct objects": lambda a, p, g: a.take(distinct_objects(a, p)) if p.roles.rules else a,
    "unobserved headings": lambda a, p, g: without_unobserved_yaw(a, p.demonstrations),
    "tilt": lambda a, p, g: with_tilt(a),
    "round headings": lambda a, p, g: without_headings(a, p.round),
    "grasped frame": lambda a, p, g: in_grasped_frames(a, g) if g else a,
}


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
    ``library``, ``drop_unobserved_yaw``, ``tilt``, ``grasped_frame``)."""

    library: Library
    filters: tuple[str, ...]

    @classmethod
    def of(
        cls, library: Library | None, drop_unobserved_yaw: bool, tilt: bool, grasped_frame: bool
    ) -> CandidateSpace:
        chosen = {"unobserved headings": drop_unobserved_yaw, "tilt": tilt}
        chosen |= {"grasped frame": grasped_frame}
        filters = tuple(name for name in FILTERS if chosen.get(name, True))
        return cls(library or Library.default(), filters)

    def fit(self, prepared: Prepared, grasped: dict) -> CandidateSet:
        """The candidates for ``prepared`` (``grasped``: gripper -> the object its action
        ends closing on, :attr:`~imitrec.scene.DemonstrationSet.grasped`)."""
        demos = prepared.demonstrations
        end_effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
        objects = [n for n, e in demos.entities.items() if e.kind == "object"]
        arrays = instantiate_all(
            list(self.library.templates), end_effectors, objects, prepared.held, demos.frame
        )
        for name in self.filters:
            arrays = FILTERS[name](arrays, prepared, grasped)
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
