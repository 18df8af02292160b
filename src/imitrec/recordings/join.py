"""Demonstrations files put together: ``imitrec join A.json B.json -o ALL.json``.

Recordings of one task come in several files: robosuite writes one ``demo.hdf5``
per session and its Panda files hold a single demonstration; two robots need two
maps.  Each is imported on its own (``import-hdf5``, ``import-bag``) and the files
are joined, provided they describe the same entities: the same frame, the same
entities with the same kinds and properties, each oriented in all or in none.  The
demonstrations keep their names where those are unique; where a name repeats, every
demonstration is prefixed with its file's label
(:func:`~imitrec.recordings.hdf5.file_labels`: its stem, else its folder).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

from ..errors import InputError
from ..scene import DemonstrationSet


def join_demonstrations(
    sets: Sequence[DemonstrationSet], action: str | None = None
) -> DemonstrationSet:
    """Every demonstration of ``sets`` in one set, in order.

    Parameters
    ----------
    sets : sequence of DemonstrationSet
        As loaded (their ``source`` names them in messages).
    action : str, optional
        The action's name; default the first set's.

    Raises
    ------
    InputError
        Naming the file whose frame or entities differ from the first's.
    """
    from .hdf5 import file_labels

    if not sets:
        raise InputError("join", "", "no file given")
    first = sets[0]
    for other in sets[1:]:
        _check_same_entities(first, other)
    names = [d.name for s in sets for d in s.demonstrations]
    prefix = len(set(names)) < len(names)
    labels = file_labels([s.source for s in sets]) if prefix else [""] * len(sets)
    demos = [
        replace(d, name=f"{label}-{d.name}" if prefix else d.name)
        for s, label in zip(sets, labels, strict=True)
        for d in s.demonstrations
    ]
    twice = [name for name, n in Counter(d.name for d in demos).items() if n > 1]
    if twice:
        raise InputError(
            sets[-1].source, "", f"a second demonstration named {twice[0]!r}: rename one"
        )
    return DemonstrationSet(
        first.action if action is None else action, first.frame, dict(first.entities), demos
    )


def _check_same_entities(first: DemonstrationSet, other: DemonstrationSet) -> None:
    if other.frame != first.frame:
        raise InputError(
            other.source, "frame", f"{other.frame!r}, but {first.source} has {first.frame!r}"
        )
    mine, theirs = set(other.entities), set(first.entities)
    if mine != theirs:
        extra, missing = sorted(mine - theirs), sorted(theirs - mine)
        parts = []
        if extra:
            parts.append(f"has {', '.join(map(repr, extra))}, which {first.source} has not")
        if missing:
            parts.append(f"lacks {', '.join(map(repr, missing))} of {first.source}")
        raise InputError(
            other.source, "entities", "; ".join(parts) + ": joined files have the same entities"
        )
    for name, entity in other.entities.items():
        reference = first.entities[name]
        for field in ("kind", "properties", "oriented"):
            if getattr(entity, field) != getattr(reference, field):
                raise InputError(
                    other.source,
                    f"entities.{name}",
                    f"{field} {getattr(entity, field)!r}, but {first.source} gives "
                    f"{getattr(reference, field)!r}",
                )
