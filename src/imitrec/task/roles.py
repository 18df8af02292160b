"""Steps by role: demonstrations that take the objects in different orders, lined up.

A whole task names its objects, and each step is learnt from that step of every
demonstration by name.  When the demonstrations take the objects in different
orders -- one person puts the round nut on its peg first, another the square one --
step 2 carries the round nut in one and the square nut in the other, and no
relation by name explains both.  What lines them up is what each step *does*:

1. **The roles of each demonstration.** For every carrying step (one that starts with
   a grasp), the object carried (the held-object test on that step of that
   demonstration alone, :mod:`~imitrec.task.carried` included) and, if the step ends
   with a release, the object it is put on: the object nearest the carried one when
   it is let go, within the gripper's widest opening (a length in the file's unit).
2. **Only where the orders differ.** If every demonstration carries the same objects
   in the same order, nothing changes.  Otherwise the *reference* is the first
   demonstration of the most common order, and every other demonstration is matched
   to it role by role: the object it carries in step ``k`` plays the part of the one
   the reference carries in step ``k``, the object it puts it on that of the
   reference's.  Objects are matched only to objects of the same kind and, where
   the file gives one, the same ``category`` property; the matching must be one to
   one (the same object may not play two parts), and the objects left over keep
   their names (or take the names left, category by category).
3. **Renamed.** Each matched demonstration's tracks are renamed so that every object
   goes by the name of the part it plays: the steps line up, and every step is
   learnt by name as usual.  A new scene is planned in the reference's order.

A demonstration that cannot be matched (a role played by objects of another
category, or one object playing two parts) is left as it is, and said so.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from ..method.held import HeldDetection
from ..scene import Demonstration, DemonstrationSet
from .carried import carrying_detection
from .events import Event
from .steps import cut, settled_start


@dataclass(frozen=True)
class Roles:
    """What each step of one demonstration does with which object.

    Attributes
    ----------
    carried : tuple of (str or None)
        Per carrying step, in order, the object carried.
    put_on : tuple of (str or None)
        Per carrying step, the object it is put on (None: no release, or nothing near).
    """

    carried: tuple[str | None, ...]
    put_on: tuple[str | None, ...]


@dataclass(frozen=True)
class Alignment:
    """How one demonstration was renamed to line up with the reference.

    Attributes
    ----------
    demonstration : str
    parts : dict of str to str
        Its object -> the name of the part it plays (only those that change).
    problem : str or None
        Why it could not be matched (then ``parts`` is empty).
    """

    demonstration: str
    parts: dict[str, str]
    problem: str | None = None


def demonstration_roles(demos: DemonstrationSet, d: int, events: list[Event]) -> Roles:
    """The objects carried and put on in each carrying step of demonstration ``d``."""
    demo = demos.demonstrations[d]
    start, _ = settled_start(demos, d)
    bounds = [start, *(e.index for e in events), len(demo.times) - 1]
    widest = max(
        (float(np.nanmax(o)) for o in demo.openings.values() if np.isfinite(o).any()),
        default=0.0,
    )
    carried, put_on = [], []
    detection = HeldDetection()
    for k in range(1, len(bounds) - 1):  # step k (0-based) runs bounds[k]..bounds[k + 1]
        if events[k - 1].kind != "grasp":
            continue
        gripper = events[k - 1].end_effector
        part = DemonstrationSet(
            demos.action, demos.frame, demos.entities, [cut(demo, bounds[k], bounds[k + 1])]
        )
        found = detection.held_in_each(part, gripper)[0]
        if found is None:
            short = carrying_detection(part, gripper, detection)
            found = None if short is None else short.held_in_each(part, gripper)[0]
        carried.append(found)
        released = k < len(events) and events[k].kind == "release"
        put_on.append(
            _put_on(demos, demo, found, bounds[k + 1], widest) if released and found else None
        )
    return Roles(tuple(carried), tuple(put_on))


def _put_on(
    demos: DemonstrationSet, demo: Demonstration, obj: str, sample: int, reach: float
) -> str | None:
    """The object nearest ``obj`` at ``sample``, within ``reach``."""
    where = demo.poses[obj][sample, :3]
    best, distance = None, reach
    for name, entity in demos.entities.items():
        if entity.kind != "object" or name == obj or name not in demo.poses:
            continue
        position = demo.poses[name][sample, :3]
        if np.isfinite(position).all() and np.linalg.norm(position - where) <= distance:
            best, distance = name, float(np.linalg.norm(position - where))
    return best


def align_roles(
    demos: DemonstrationSet, events: list[list[Event]]
) -> tuple[DemonstrationSet, list[Alignment]]:
    """``demos`` with every demonstration's objects renamed by the part they play.

    Returns ``demos`` itself and no alignment where every demonstration carries the
    same objects in the same order (see the module).
    """
    roles = [demonstration_roles(demos, d, e) for d, e in enumerate(events)]
    orders = [r.carried for r in roles]
    longest = max(len(o) for o in orders)
    common = Counter(o for o in orders if len(o) == longest).most_common(1)[0][0]
    if all(_agrees(o, common) for o in orders):
        return demos, []
    reference = roles[orders.index(common)]
    renamed, alignments = [], []
    for demo, mine in zip(demos.demonstrations, roles, strict=True):
        if _agrees(mine.carried, reference.carried):
            renamed.append(demo)
            continue
        parts, problem = _match(demos, mine, reference)
        alignments.append(Alignment(demo.name, parts if problem is None else {}, problem))
        renamed.append(demo if problem is not None else _renamed(demo, parts))
    return replace(demos, demonstrations=renamed), alignments


def _agrees(order: tuple, reference: tuple) -> bool:
    """Whether ``order`` carries what ``reference`` does, step by step, as far as it goes
    (an object not found carried agrees with any)."""
    return all(a is None or a == b for a, b in zip(order, reference, strict=False))


def _match(
    demos: DemonstrationSet, mine: Roles, reference: Roles
) -> tuple[dict[str, str], str | None]:
    """Its object -> the reference's whose part it plays (a permutation), or a problem."""
    pairs: dict[str, str] = {}
    roles = [
        *zip(mine.carried, reference.carried, strict=False),
        *zip(mine.put_on, reference.put_on, strict=False),
    ]
    for a, b in roles:
        if a is None or b is None:
            continue
        if _category(demos, a) != _category(demos, b):
            return {}, f"{a!r} would play {b!r}'s part, an object of another category"
        if pairs.get(a, b) != b or b in {v for u, v in pairs.items() if u != a}:
            return {}, f"{a!r} or {b!r} would play two parts"
        pairs[a] = b
    objects = [n for n, e in demos.entities.items() if e.kind == "object"]
    taken = set(pairs.values())
    left = [n for n in objects if n not in pairs and n not in taken]
    free = [n for n in objects if n not in pairs]  # objects still to be given a name
    names = [n for n in objects if n not in taken]  # names still to give
    for name in left:  # keeps its own name where it is free
        pairs[name] = name
        free.remove(name)
        names.remove(name)
    for name in list(free):
        same = [n for n in names if _category(demos, n) == _category(demos, name)]
        chosen = (same or names)[0]
        pairs[name] = chosen
        names.remove(chosen)
    return {a: b for a, b in pairs.items() if a != b}, None


def _category(demos: DemonstrationSet, name: str):
    return demos.entities[name].properties.get("category")


def _renamed(demo: Demonstration, parts: dict[str, str]) -> Demonstration:
    """``demo`` with object ``a``'s track under the name ``parts[a]``."""
    poses = {parts.get(name, name): track for name, track in demo.poses.items()}
    return Demonstration(demo.name, demo.times, poses, demo.openings)


def alignment_sentences(alignments: list[Alignment]) -> list[str]:
    """What ``--explain`` says of demonstrations that took the objects in another order."""
    out = []
    for a in alignments:
        if a.problem:
            out.append(
                f"{a.demonstration!r} takes the objects in another order and could not be "
                f"lined up with the others ({a.problem}): it is learnt by name."
            )
            continue
        played = ", ".join(f"{mine!r} plays {theirs!r}'s part" for mine, theirs in a.parts.items())
        out.append(
            f"{a.demonstration!r} takes the objects in another order: {played} (each step "
            "by what it does)."
        )
    return out
