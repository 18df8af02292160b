"""Ties decided by contact: the frame of the object the mover ends at, not of one far away.

With few demonstrations and objects that never move, several candidates explain the
demonstrations exactly as well: the carried nut ends on its peg every time, and
relative to the peg, to the other nut lying still and to the robot its end is the same
each time -- every feature's entropy is the same (zero with two demonstrations).  Eq.
(10) then prefers the candidate with more features (the nut relative to the other nut
*and* the peg, fused), and among equals the paper's order of the library and of the
declarations, which may pick the other nut.  With the option ``contact_ties``
(``robust``) the candidates as predictable per feature as the best one
(:func:`by_contact`: within what the demonstrations can tell apart) go first by how
near their frames are to where their *mover* ends
-- the held object its gripper carries, or the gripper itself -- in the
demonstrations: the object the nut ends on, not one 14 cm away, nor the robot's frame
(infinitely far).  The decision's explanation says that the demonstrations could not
tell them apart (:func:`tie_sentence`).
"""

from __future__ import annotations

import numpy as np

from ..poses import pose_is_missing


def contact_distances(theta: list, held: dict, index: dict, ends: np.ndarray, robot: str):
    """Per candidate of ``Theta`` ``(C,)``: how far its frames are from its mover at the
    demonstrations' ends -- the mean over the demonstrations of the distance from the
    mover's end position to the frame's, for its farthest frame; ``inf`` for the
    robot's frame (``robot``) or a frame never seen with the mover.

    ``theta``: the candidates; ``held``: end effector -> held object; ``index``: entity
    -> its column of ``ends``, the demonstrations' end poses ``(D, E, 7)``.
    """
    seen = ~pose_is_missing(ends)  # (D, E)
    positions = np.where(seen[..., None], ends[..., :3], np.nan)
    out = np.full(len(theta), np.inf)
    cache: dict[tuple[str, str], float] = {}
    for c, candidate in enumerate(theta):
        gripper = candidate.binding.get("gripper")
        mover = held.get(gripper) or gripper
        farthest = 0.0
        for frame in candidate.frames:
            key = (mover, frame)
            if key not in cache:
                cache[key] = _mean_distance(positions, index, mover, frame, robot)
            farthest = max(farthest, cache[key])
        out[c] = farthest if candidate.frames else np.inf
    return out


def _mean_distance(positions, index, mover: str | None, frame: str, robot: str) -> float:
    if frame == robot or mover not in index or frame not in index:
        return np.inf
    gaps = np.linalg.norm(positions[:, index[mover]] - positions[:, index[frame]], axis=-1)
    gaps = gaps[np.isfinite(gaps)]
    return float(gaps.mean()) if len(gaps) else np.inf


def resolution(demonstrations: int) -> float:
    """Nats: the entropy one of ``demonstrations`` ending apart from all the others gives
    a feature whose ends otherwise share a bin, ``H(1/D, 1 - 1/D)`` -- the smallest
    difference in one feature's entropy that the demonstrations can show."""
    share = 1.0 / max(demonstrations, 2)
    return float(-share * np.log(share) - (1 - share) * np.log(1 - share))


def by_contact(
    ranked: np.ndarray,
    log_likelihood: np.ndarray,
    dimensions: np.ndarray,
    contact: np.ndarray,
    demonstrations: int,
) -> np.ndarray:
    """Every scene's ranking ``(M, C)`` with the candidates that explain the
    demonstrations as well as its best one first, nearest frames first.

    "As well": an entropy per feature (``-log_likelihood / L``) within what the
    ``demonstrations`` can tell apart of the best-ranked candidate's -- less than
    :func:`resolution` divided by its ``L``, one demonstration ending in another bin
    in one of its features (at 5 demonstrations and 6 features: 0.083 nats); among
    them the order is ``contact``'s (:func:`contact_distances`), then their own.  The
    other candidates follow in their order.  A scene whose best candidate is alone in
    its class keeps its ranking.
    """
    per_feature = np.where(
        dimensions > 0, -np.asarray(log_likelihood) / np.maximum(dimensions, 1), np.nan
    )  # (M, C)
    ordered = np.take_along_axis(per_feature, ranked, axis=1)
    best = ordered[:, :1]
    tolerance = resolution(demonstrations) / np.maximum(dimensions[ranked[:, :1]], 1)  # (M, 1)
    alike = np.abs(ordered - best) < tolerance  # NaN (not instantiable) is never alike
    position = np.broadcast_to(np.arange(ranked.shape[1]), ranked.shape)
    near = np.where(alike, contact[ranked], np.inf)
    order = np.lexsort((position, near, ~alike), axis=-1)
    return np.take_along_axis(ranked, order, axis=1)


def tie_sentence(model, decision) -> str:
    """What ``decision``'s explanation says when ``contact_ties`` chose among candidates
    that explain the demonstrations equally (:func:`by_contact`) in other frames than
    the chosen one's; ``""`` otherwise."""
    if not getattr(model, "contact_ties", False) or len(decision.candidates) < 2:
        return ""
    chosen = decision.candidates[0]
    count = len(model.demonstrations_.demonstrations)
    tolerance = resolution(count) / max(chosen.dimensions, 1)

    def per_feature(candidate) -> float:
        return -candidate.log_likelihood / max(candidate.dimensions, 1)

    def where(candidate) -> str:
        frames = [n for r, n in candidate.binding.items() if r not in ("gripper", "held")]
        return " and ".join(f"the {n}" for n in frames) if frames else "the robot's frame"

    others = list(
        dict.fromkeys(
            where(c)
            for c in decision.candidates[1:]
            if abs(per_feature(c) - per_feature(chosen)) < tolerance and where(c) != where(chosen)
        )
    )
    if not others:
        return ""
    gripper = chosen.binding.get("gripper")
    mover = model.held_.get(gripper) or gripper
    shown = "; ".join(others[:3]) + ("; and more" if len(others) > 3 else "")
    return (
        f"; the demonstrations end about as predictably relative to {shown} (entropy "
        f"{per_feature(chosen):.2g} per feature, within what {count} demonstrations can "
        "tell apart): they could not tell these apart, "
        f"and the choice is the relation to {where(chosen)}, nearest to where the {mover} "
        "ends (the robot's frame counts as far)"
    )


def grasped_by_contact(events: list[tuple[str, str]], k: int, following) -> dict[str, str]:
    """End effector -> the object step ``k`` (0-based) closes on, by contact, where the
    next step's held detection found none (a recording that ends soon after the grasp:
    robosuite's Lift lifts the cube 3 cm, short of the held test's 5 cm travel).

    The object that stays within the held test's tolerances in the gripper's frame
    throughout the next step (``following``, its demonstrations) in every demonstration
    that shows both, however little it travels; among several, the nearest to the
    gripper (smallest mean position deviation).  Empty where step ``k`` does not end
    with a grasp or no object stays with the gripper.
    """
    from .held import HeldDetection

    if following is None or k >= len(events) or events[k][0] != "grasp":
        return {}
    end_effector = events[k][1]
    detection = HeldDetection()
    found = detection.rigidity(following, end_effector)
    if not found.objects:
        return {}
    seen = np.isfinite(found.length)
    within = (found.length <= detection.tolerance_length) & (
        found.angle <= detection.tolerance_angle
    )
    rigid = seen.any(axis=0) & (within | ~seen).all(axis=0)
    if not rigid.any():
        return {}
    mean = np.where(rigid, np.nanmean(np.where(seen, found.length, np.nan), axis=0), np.inf)
    return {end_effector: found.objects[int(np.argmin(mean))]}
