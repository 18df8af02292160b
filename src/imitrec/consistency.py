"""No silent wrong answer: files that disagree with the rest, named before they are used.

Three mistakes give answers that are wrong by metres and say nothing:

* **a unit** -- one demonstration, or the scene, in millimetres among metres: every
  relation to it is a thousand times off (:func:`unit_problem`);
* **a quaternion order** -- quaternions written ``[w, x, y, z]`` where the format reads
  ``[x, y, z, w]``: an object standing upright reads as lying on its side or upside
  down, and the goals mapped through it point under the table
  (:func:`order_problem`);
* **a whole task without openings** -- a pick-and-place recorded as one motion: the
  object moves, but is not held from start to end, so no relation to it explains the
  demonstrations and the goal is expressed relative to something else
  (:func:`moved_without_being_held`, a warning).

Each compares a file with the others it is used with, never with an absolute
expectation: a file all in millimetres, or all in ``wxyz``, is consistent and decided as
it is (``robust``'s bins scale to the unit).  The checks read the poses only; they do
not change any decision on files that pass them.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError, place
from .poses import pose_is_missing
from .scene import DemonstrationSet, Scene

#: A file whose typical distance from the frame's origin is this many times larger (or
#: smaller) than the others' is in another unit (metres against millimetres is 1000).
UNIT_RATIO = 30.0

#: Degrees: an object within this of upright stands; beyond twice as much it lies.
UPRIGHT = 25.0


def _objects(entities: dict) -> list[str]:
    return [n for n, e in entities.items() if e.kind in ("object", "end_effector") and e.oriented]


def typical_distance(poses: dict[str, np.ndarray], names: list[str]) -> float:
    """The median distance from the frame's origin of the entities ``names`` in
    ``poses`` (each ``(..., 7)``; unseen poses ignored); NaN if none is seen."""
    values = []
    for name in names:
        track = np.asarray(poses.get(name, np.full(7, np.nan)), dtype=float).reshape(-1, 7)
        seen = track[~pose_is_missing(track)]
        values.append(np.linalg.norm(seen[:, :3], axis=1))
    joined = np.concatenate(values) if values else np.zeros(0)
    joined = joined[np.isfinite(joined)]
    return float(np.median(joined)) if len(joined) else float("nan")


def tilts(quaternions: np.ndarray, order: str = "xyzw") -> np.ndarray:
    """Degrees between each rotation's z axis and the frame's ``(...)``: how far an
    object is from upright, its quaternions ``(..., 4)`` read in ``order``."""
    q = np.asarray(quaternions, dtype=float)
    if order == "wxyz":
        q = np.concatenate([q[..., 1:], q[..., :1]], axis=-1)
    x, y, z, w = np.moveaxis(q, -1, 0)
    norm = np.sum(q**2, axis=-1)
    # the z-z entry of the rotation matrix of a (normalised) quaternion
    zz = 1.0 - 2.0 * (x**2 + y**2) / np.where(norm > 0, norm, 1.0)
    return np.rad2deg(np.arccos(np.clip(zz, -1.0, 1.0)))


def _start_tilts(poses: dict[str, np.ndarray], names: list[str], order: str) -> np.ndarray:
    out = []
    for name in names:
        track = np.asarray(poses.get(name, np.full(7, np.nan)), dtype=float).reshape(-1, 7)
        seen = track[~pose_is_missing(track)]
        if len(seen):
            out.append(tilts(seen[0, 3:], order))
    return np.array(out)


def unit_problem(distance: float, others: float) -> str:
    """Why a file whose typical distance is ``distance`` cannot be in the unit of files
    whose typical distance is ``others`` (``""`` if it can)."""
    if not (np.isfinite(distance) and np.isfinite(others)) or min(distance, others) <= 0:
        return ""
    ratio = distance / others
    if 1 / UNIT_RATIO <= ratio <= UNIT_RATIO:
        return ""
    guess = ""
    if 300 <= ratio <= 3000:
        guess = ": is it in millimetres?"
    elif 1 / 3000 <= ratio <= 1 / 300:
        guess = ": is it in metres, the others in millimetres?"
    return (
        f"its positions are {ratio:.3g} times as far from the frame's origin as the "
        f"demonstrations' (median {distance:.4g} against {others:.4g}), another unit{guess}"
    )


def order_problem(standing: float, as_given: np.ndarray, as_wxyz: np.ndarray) -> str:
    """Why quaternions look written ``[w, x, y, z]``: the demonstrations' objects stand
    upright (``standing``, the share of them within :data:`UPRIGHT`), while these
    (tilts ``as_given``, degrees) all lie beyond twice as much and would stand if
    read as ``wxyz`` (``as_wxyz``); ``""`` otherwise."""
    if standing < 0.9 or not len(as_given):
        return ""
    if (as_given > 2 * UPRIGHT).all() and (as_wxyz <= UPRIGHT).all():
        return (
            f"every orientation is {np.min(as_given):.0f}-{np.max(as_given):.0f} degrees from "
            "upright where the demonstrations' objects stand, and upright if read as "
            "[w, x, y, z]: quaternions are [x, y, z, w] (scalar last)"
        )
    return ""


def check_demonstrations(demos: DemonstrationSet) -> None:
    """:class:`InputError` naming a demonstration in another unit or quaternion order
    than the others (at least three demonstrations: with two, neither is "the rest")."""
    runs = demos.demonstrations
    if len(runs) < 3:
        return
    names = _objects(demos.entities)
    distances = np.array([typical_distance(d.poses, names) for d in runs])
    for k, demo in enumerate(runs):
        others = np.delete(distances, k)
        problem = unit_problem(distances[k], float(np.nanmedian(others)))
        if problem:
            raise InputError(demos.source, f"demonstrations[{k}]", f"{demo.name!r}: {problem}")
    given = [_start_tilts(d.poses, names, "xyzw") for d in runs]
    for k, demo in enumerate(runs):
        others = np.concatenate([t for j, t in enumerate(given) if j != k] or [np.zeros(0)])
        standing = float(np.mean(others <= UPRIGHT)) if len(others) else 0.0
        problem = order_problem(standing, given[k], _start_tilts(demo.poses, names, "wxyz"))
        if problem:
            raise InputError(demos.source, f"demonstrations[{k}]", f"{demo.name!r}: {problem}")


def check_scene(demos: DemonstrationSet, scene: Scene) -> None:
    """:class:`InputError` if ``scene`` is in another unit or quaternion order than the
    demonstrations it is decided with."""
    names = _objects(demos.entities)
    starts = {n: np.stack([d.poses[n][0] for d in demos.demonstrations if n in d.poses])
              for n in names if any(n in d.poses for d in demos.demonstrations)}  # fmt: skip
    known = [n for n in names if n in scene.poses and n not in scene.unoriented]
    problem = unit_problem(
        typical_distance(scene.poses, known), typical_distance(starts, list(starts))
    )
    if problem:
        raise InputError(scene.source, place(scene.where, "poses"), problem)
    given = np.concatenate([tilts(starts[n][:, 3:]) for n in starts] or [np.zeros(0)])
    given = given[np.isfinite(given)]
    standing = float(np.mean(given <= UPRIGHT)) if len(given) else 0.0
    mine = _start_tilts(scene.poses, known, "xyzw")
    problem = order_problem(standing, mine, _start_tilts(scene.poses, known, "wxyz"))
    if problem:
        raise InputError(scene.source, place(scene.where, "poses"), problem)


def moved_without_being_held(demos: DemonstrationSet) -> str:
    """The warning for a single-motion file (no openings) in which an object travels at
    least the held test's ``min_travel`` (5 cm, in the file's unit) in a demonstration
    without being held throughout that demonstration (the held test of each
    demonstration alone, :meth:`~imitrec.method.held.HeldDetection.held_in_each`): it
    looks like a whole task recorded without openings.  ``""`` if there is none."""
    from .method.held import HeldDetection

    if demos.has_openings:
        return ""
    detection = HeldDetection()
    moving = detection.movable(demos)
    if not moving:
        return ""
    held = [set() for _ in demos.demonstrations]
    for name, entity in demos.entities.items():
        if entity.kind == "end_effector":
            for d, obj in enumerate(detection.held_in_each(demos, name)):
                held[d].add(obj)
    for name in moving:
        for d, demo in enumerate(demos.demonstrations):
            track = demo.poses.get(name)
            if track is None or name in held[d]:
                continue
            seen = track[~pose_is_missing(track)]
            if len(seen) < 2:
                continue
            travel = float(np.max(np.linalg.norm(seen[:, :3] - seen[0, :3], axis=1)))
            if travel >= detection.min_travel:
                return (
                    f"{demos.source}: {name!r} moves {travel:.3g} in {demo.name!r} without "
                    "being held from start to end: the file looks like a whole task (reach, "
                    "carry, release) recorded without openings; give each end effector's "
                    "'opening' so that it is cut into its steps (see Whole tasks)"
                )
    return ""


def own_choices(estimator) -> list:
    """The candidate each demonstration's own start chooses (``Theta``'s rows, best
    first), for an estimator fitted by :class:`~imitrec.method.what_to_imitate.WhatToImitate`;
    computed once and kept on the estimator."""
    cached = getattr(estimator, "_own_choices", None)
    if cached is not None:
        return cached
    demos = estimator.demonstrations_
    scenes = [
        Scene(demos.frame, {n: p[0] for n, p in d.poses.items()}) for d in demos.demonstrations
    ]
    # scored in chunks: a batch of M scenes holds M x D x F numbers, so all D starts at
    # once would grow with the square of the demonstrations (a scene's scores are the
    # same in any batch)
    chunk = max(1, OWN_CHOICES_PAIRS // len(scenes))
    out = []
    for start in range(0, len(scenes), chunk):
        batch, rows = estimator.score_many(scenes[start : start + chunk])
        out += [
            estimator.fitted_.theta[int(batch.ranking[r][0])]
            for r in rows
            if not isinstance(r, InputError)
        ]
    estimator._own_choices = out
    return out


#: Scenes times demonstrations of one batch of :func:`own_choices` at most.
OWN_CHOICES_PAIRS = 40_000


def fallback_warning(estimator, scene: Scene, decision, step: int | None = None) -> str:
    """The warning for a decision made without an object every demonstration's own
    choice is relative to (the goal object, absent from ``scene``): it names the object
    and the fallback; ``""`` when the scene has it, or the demonstrations' own choices
    share no object.  ``step`` (1-based): the decision is that step of a whole task,
    ``estimator`` the step's, ``scene`` the one the step starts from; the warning
    names the step."""
    if not hasattr(estimator, "fitted_") or not hasattr(estimator, "score_many"):
        return ""
    frame = estimator.demonstrations_.frame
    prepared = estimator.fitted_.prepared
    rules = prepared.roles.rules
    taken = {n for n, o in prepared.resolve_rules(scene).items() if o is not None}

    def absent(name: str) -> bool:  # a rule's entity, or an object found by its alias, is there
        return name != frame and name not in scene.poses and name not in rules and name not in taken

    if not any(absent(f) for c in estimator.fitted_.theta for f in c.frames):
        return ""  # every frame is there: nothing to compute
    choices = own_choices(estimator)
    if not choices:
        return ""
    shared = set.intersection(*(set(c.frames) for c in choices))
    missing = sorted(n for n in shared if absent(n))
    if not missing:
        return ""
    templates = sorted({c.template.name for c in choices})
    free = ", ".join(
        f"{k}={v}" for k, v in decision.binding.items() if k not in ("gripper", "held")
    )
    fallback = f"{decision.template}({free})" if free else decision.template
    where = f" (step {step})" if step is not None else ""
    return (
        f"{scene.source}{where}: {', '.join(map(repr, missing))} is not in the scene, and "
        f"every demonstration's own start{' of the step' if where else ''} is decided "
        f"relative to it ({', '.join(templates)}): "
        f"decided by the fallback {fallback} instead; check that the scene shows "
        "the object the action is about"
    )
