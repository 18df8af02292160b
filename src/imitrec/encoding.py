"""The decision's document (``imitrec/decision@1``, SPEC section 3) and its JSON text.

A :class:`~imitrec.method.decision.Decision` (and a whole task's
:class:`~imitrec.task.plan.Plan`) knows nothing of files: its document is made here,
with the file formats (:func:`decision_document`, :func:`plan_document`), and written
as one line of JSON (:func:`decision_json`, :func:`plan_json`), by the thousand.

``json.dumps`` of a 20 kB decision cost more than deciding it; :func:`dumps_line`
writes the same document with orjson, about ten times faster (measured in
docs/performance.md).  Read back, the document is the one the standard library
wrote: the same keys in the same order, and every number the same ``float``
(both write the shortest text that reads back to the same double).  The bytes
differ (no spaces after ``:`` and ``,``, non-ASCII text as UTF-8 instead of
``\\u`` escapes) and are the same for the same document, always.

As with ``json.dumps(..., allow_nan=False)``, a number that is not finite (NaN,
infinity) is refused with :class:`ValueError`: JSON has no such numbers, and
orjson would write ``null`` for them.  Numpy arrays and scalars are written as
lists and numbers.

A trajectory is most of a decision's document (49 samples of two poses: 20 kB,
about 700 numbers); :func:`samples_json` writes its samples from the arrays,
byte for byte the text :func:`dumps_line` writes for :func:`trajectory_samples`'
lists and dicts, without building them (orjson writes a numpy ``float64`` as it
writes the same Python ``float``).  A document holds that text as an
``orjson.Fragment``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import orjson

if TYPE_CHECKING:
    from .method.decision import CandidateRows, CandidateScore, Decision
    from .task.plan import Plan, Step

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY

#: The fields of a decision document (``imitrec/decision@1``), in its order (``rules``
#: is there only when a role is bound by a rule); a whole task's plan has ``steps`` too.
DECISION_FIELDS = (
    "format",
    "method",
    "template",
    "binding",
    "rules",
    "score",
    "demonstration",
    "goal",
    "trajectory",
    "candidates",
)


def dumps_line(document: Any) -> str:
    """``document`` as compact JSON on one line (no line break at its end).

    An ``orjson.Fragment`` in it is written as it is (its numbers are not checked
    here: :func:`samples_json` makes fragments only of finite numbers).

    Raises
    ------
    ValueError
        If the document holds a number that is not finite, naming where
        (``goal.cup.position[0]``).
    TypeError
        For a value JSON cannot hold (orjson's ``JSONEncodeError``).
    """
    return dumps_json(document).decode("utf-8")


def dumps_json(document: Any) -> bytes:
    """:func:`dumps_line` as UTF-8 bytes (what is written to a file, without decoding it)."""
    text = orjson.dumps(document, option=_OPTIONS)
    # orjson writes NaN and infinities as null: only a document with a null can hold one
    if b"null" in text and not _all_finite(document):
        place = _not_finite(document, "")
        raise ValueError(f"{place or 'the document'}: a number that is not finite")
    return text


_CONTAINERS = (dict, list, tuple)


def _all_finite(document: Any) -> bool:
    """Whether every number in ``document`` is finite.

    The quick question :func:`_not_finite` answers with a place: a plan holds nulls of
    its own (``held``, ``grip``), so every plan is asked, and this walk builds no place
    and calls nothing per number (a loop over a stack, the numbers tested inline).
    """
    import numpy as np  # here, not at the top: `imitrec --help` does not load numpy

    isfinite = math.isfinite
    stack = [document]
    while stack:
        node = stack.pop()
        kind = type(node)
        if kind is dict:
            node = node.values()
        elif kind is not list and kind is not tuple:
            if isinstance(node, np.ndarray):
                if node.dtype.kind in "fc" and not np.isfinite(node).all():
                    return False
            elif (kind is float or isinstance(node, np.floating)) and not isfinite(node):
                return False
            continue
        for value in node:
            kind = type(value)
            if kind is float:
                if not isfinite(value):
                    return False
            elif kind in _CONTAINERS or isinstance(value, (np.ndarray, np.floating)):
                stack.append(value)
    return True


def _not_finite(node: Any, place: str) -> str | None:
    """The place of the first number in ``node`` that is not finite, or None."""
    import numpy as np

    kind = type(node)
    if kind is float or isinstance(node, np.floating):
        return None if math.isfinite(node) else place
    if kind is dict:
        for key, value in node.items():
            found = _not_finite(value, f"{place}.{key}" if place else str(key))
            if found is not None:
                return found
    elif kind is list or kind is tuple:
        for i, value in enumerate(node):
            found = _not_finite(value, f"{place}[{i}]")
            if found is not None:
                return found
    elif isinstance(node, np.ndarray) and node.dtype.kind in "fc":
        bad = np.argwhere(~np.isfinite(node))
        if len(bad):
            return place + "".join(f"[{i}]" for i in bad[0])
    return None


# --------------------------------------------------------------------------- trajectories


def trajectory_samples(times: Any, tracks: Mapping[str, Any]) -> list[dict[str, Any]]:
    """A trajectory as the document's samples ``{"time", "poses"}`` (SPEC section 3).

    Parameters
    ----------
    times : array_like, shape (T,)
        Seconds from the start.
    tracks : mapping of str to array_like, shape (T, 7)
        Per entity, its poses ``[x, y, z, qx, qy, qz, qw]``.

    Returns
    -------
    list of dict
        ``[{"time": t, "poses": {name: {"position": [x, y, z], "orientation": [qx, qy,
        qz, qw]}}}, ...]``, every number a Python ``float``.
    """
    import numpy as np

    # whole arrays to Python floats at once (tolist), one pose dict per sample
    names, poses = [], []
    for name, track in tracks.items():
        track = np.asarray(track, dtype=float)
        names.append(name)
        poses.append(
            [
                {"position": p, "orientation": o}
                for p, o in zip(track[:, :3].tolist(), track[:, 3:].tolist(), strict=True)
            ]
        )
    times = np.asarray(times, dtype=float).tolist()
    return [
        {"time": t, "poses": dict(zip(names, sample, strict=True))}
        for t, *sample in zip(times, *poses, strict=True)
    ]


def samples_json(times: Any, tracks: Mapping[str, Any]) -> bytes | None:
    """``dumps_line(trajectory_samples(times, tracks))`` as bytes, written from the arrays.

    orjson writes the numbers of three arrays (the times, every sample's positions,
    every sample's orientations), whose texts are cut apart at their separators and
    joined with the document's text between them (:func:`_samples_text`, kept per
    entities and length).  About twice as fast as building the dicts.

    Returns None where :func:`trajectory_samples` must be written instead: a
    number that is not finite (refused, at its place, by :func:`dumps_line`) or
    tracks whose shapes do not match the times.
    """
    import numpy as np

    times = np.asarray(times, dtype=float)
    names = tuple(tracks)
    if times.ndim != 1 or not all(type(name) is str for name in names):
        return None
    count, entities = len(times), len(names)
    if count == 0 or entities == 0:
        return None
    poses = np.empty((count, entities, 7))
    for e, name in enumerate(names):
        track = np.asarray(tracks[name], dtype=float)
        if track.shape != (count, 7):
            return None
        poses[:, e] = track
    if not (np.isfinite(poses).all() and np.isfinite(times).all()):
        return None
    poses = poses.reshape(count * entities, 7)
    stamps = orjson.dumps(times, option=_OPTIONS)[1:-1].split(b",")
    # (N, k) arrays are written [[a,b,c],[d,e,f]]: one piece "a,b,c" per row
    positions = orjson.dumps(poses[:, :3].copy(), option=_OPTIONS)[2:-2].split(b"],[")
    orientations = orjson.dumps(poses[:, 3:].copy(), option=_OPTIONS)[2:-2].split(b"],[")
    width = 2 * (1 + 2 * entities)  # a sample's pieces: text, numbers, text, numbers, ...
    out: list[bytes | None] = [None] * (count * width + 1)
    out[0::2] = _samples_text(names, count)
    out[1::width] = stamps
    for e in range(entities):
        out[3 + 4 * e :: width] = positions[e::entities]
        out[5 + 4 * e :: width] = orientations[e::entities]
    return b"".join(out)  # type: ignore[arg-type]


def encoded_samples(times: Any, tracks: Mapping[str, Any]) -> Any:
    """The samples of :func:`trajectory_samples` for a document :func:`dumps_line` writes:
    their text (``orjson.Fragment`` of :func:`samples_json`), else the samples themselves."""
    text = samples_json(times, tracks)
    return trajectory_samples(times, tracks) if text is None else orjson.Fragment(text)


@lru_cache(maxsize=256)
def _samples_text(names: tuple[str, ...], count: int) -> list[bytes]:
    """The text of ``count`` samples of ``names`` between their numbers' pieces.

    ``[{"time":`` *t* ``,"poses":{"gripper":{"position":[`` *x,y,z*
    ``],"orientation":[`` *qx,qy,qz,qw* ``]},"cup":{...}}},{"time":`` ... ``]}}}]``:
    ``count * (1 + 2 * len(names)) + 1`` pieces.
    """
    keys = [orjson.dumps(name) for name in names]
    out = []
    for s in range(count):
        out.append((b"[" if s == 0 else b"]}}},") + b'{"time":')
        for e, key in enumerate(keys):
            out.append((b',"poses":{' if e == 0 else b"]},") + key + b':{"position":[')
            out.append(b'],"orientation":[')
    out.append(b"]}}}]")
    return out


# --------------------------------------------------------------------------- decisions


def decision_document(
    decision: Decision, fields: Collection[str] | None = None, *, encoded: bool = False
) -> dict[str, Any]:
    """The ``imitrec/decision@1`` document of ``decision``, or only its ``fields`` (compact).

    Parameters
    ----------
    decision : Decision
    fields : collection of str, optional
        Names of :data:`DECISION_FIELDS` to keep, in the document's order whatever
        their order here; None keeps all.  A field left out is not computed (the
        trajectory is not mapped, the candidates not listed).
    encoded : bool
        The trajectory as its JSON text (an ``orjson.Fragment`` that :func:`dumps_line`
        writes as it is, see :func:`samples_json`) instead of its samples: the same
        line of JSON, faster.
    """
    from .files import DECISION_FORMAT, pose_to_dict

    if encoded:
        trajectory = lambda: encoded_samples(decision.times, decision.trajectory)  # noqa: E731
    else:
        trajectory = lambda: trajectory_samples(decision.times, decision.trajectory)  # noqa: E731
    parts: list[tuple[str, Callable[[], Any]]] = [
        ("format", lambda: DECISION_FORMAT),
        ("method", lambda: decision.method),
        ("template", lambda: decision.template),
        ("binding", lambda: dict(decision.binding)),
    ]
    if decision.rules:
        parts.append(("rules", lambda: dict(decision.rules)))
    parts += [
        ("score", lambda: float(decision.score)),
        ("demonstration", lambda: decision.demonstration),
        ("goal", lambda: {name: pose_to_dict(pose) for name, pose in decision.goal.items()}),
        ("trajectory", trajectory),
        ("candidates", lambda: _candidates(decision.candidates, encoded)),
    ]
    return document_fields(parts, fields)


#: Up to this many candidates, a decision's are written from their documents (each
#: feature's text written once costs more than it saves; paper-sized decisions have 3).
FEW_CANDIDATES = 8


def _candidates(candidates: Sequence[CandidateScore], encoded: bool) -> Any:
    """The decision's ``"candidates"``; ``encoded``: their JSON text where they are listed
    from arrays (:func:`candidates_json`)."""
    listed_from = getattr(candidates, "rows", None)  # a LazyCandidates' arrays
    rows = listed_from() if encoded and listed_from is not None else None
    # from the arrays where it pays: a few candidates are written faster as their dicts
    many = rows is not None and len(rows.order) > FEW_CANDIDATES
    text = candidates_json(rows) if many else None
    if text is not None:
        return orjson.Fragment(text)
    return [candidate_document(c) for c in candidates]


def candidates_json(rows: CandidateRows) -> bytes | None:
    """``dumps_json`` of the candidates' documents, written from the arrays they are
    listed from (:class:`~imitrec.method.decision.CandidateRows`).

    Each feature's text is written once and joined into every candidate that lists it
    (with 21 objects, 230 candidates list 20 features each, of 60), without a
    :class:`~imitrec.method.decision.CandidateScore` or a dict per feature.  None where
    a number is not finite (the documents are then written, and refused at its place,
    as always).
    """
    import numpy as np

    order = rows.order
    if not (
        np.isfinite(rows.entropy).all()
        and np.isfinite(rows.score[order]).all()
        and np.isfinite(rows.log_likelihood[order]).all()
    ):
        return None
    features = [
        orjson.dumps({"name": name, "entropy": entropy, "fallback": fallback})
        for name, entropy, fallback in zip(
            rows.names, rows.entropy.tolist(), rows.fallback.tolist(), strict=True
        )
    ]
    score, log_likelihood = rows.score.tolist(), rows.log_likelihood.tolist()
    out = []
    for c in order.tolist():
        template, _, dimensions, columns, experts = rows.parts[c]
        binding, rules = rows.binding(c)
        listed = b"[" + b",".join(map(features.__getitem__, columns)) + b"]"
        document = {
            "template": template,
            "binding": binding,
            "score": score[c],
            "log_likelihood": log_likelihood[c],
            "dimensions": dimensions,
            "features": orjson.Fragment(listed),
            "experts": list(experts),
        }
        if rules:
            document["rules"] = rules
        out.append(document)
    return orjson.dumps(out)


def decision_json(decision: Decision, fields: Collection[str] | None = None) -> bytes:
    """The document as one line of JSON in UTF-8 (no line break): the text of
    ``dumps_line(decision_document(decision, fields))``, the trajectory written from
    its arrays."""
    return dumps_json(decision_document(decision, fields, encoded=True))


def candidate_document(candidate: CandidateScore) -> dict[str, Any]:
    """One scored candidate of a decision's ``"candidates"``."""
    out = {
        "template": candidate.template,
        "binding": dict(candidate.binding),
        "score": float(candidate.score),
        "log_likelihood": float(candidate.log_likelihood),
        "dimensions": int(candidate.dimensions),
        "features": [
            {"name": f.name, "entropy": float(f.entropy), "fallback": bool(f.fallback)}
            for f in candidate.features
        ],
        "experts": list(candidate.experts),
    }
    if candidate.rules:
        out["rules"] = dict(candidate.rules)
    return out


def document_fields(
    parts: Sequence[tuple[str, Callable[[], Any]]], fields: Collection[str] | None
) -> dict[str, Any]:
    """A document of ``parts`` in their order, only those named in ``fields`` (None: all).

    Each part is ``(name, compute)``; a part left out is never computed, so a compact
    decision does not map its trajectory nor list its candidates.
    """
    keep = (lambda name: True) if fields is None else set(fields).__contains__
    return {name: compute() for name, compute in parts if keep(name)}


# --------------------------------------------------------------------------- plans


def plan_document(
    plan: Plan, fields: Collection[str] | None = None, *, encoded: bool = False
) -> dict[str, Any]:
    """The ``imitrec/decision@1`` document of a whole task, with ``"steps"``
    (:mod:`imitrec.task.plan` says what each field holds).

    Parameters
    ----------
    plan : Plan
    fields : collection of str, optional
        As for :func:`decision_document`: only these fields of the whole task's
        document and of every step's (which keeps ``"step"``, ``"held"`` and
        ``"grip"``); ``"steps"`` is always there.
    encoded : bool
        As for :func:`decision_document`: every trajectory as its JSON text, for
        :func:`dumps_line`.
    """
    from .files import DECISION_FORMAT, pose_to_dict

    trajectory = (
        (lambda: _encoded_plan_trajectory(plan)) if encoded else (lambda: plan_trajectory(plan))
    )
    out = document_fields(
        [
            ("format", lambda: DECISION_FORMAT),
            ("method", lambda: plan.method),
            ("template", lambda: plan.template),
            ("binding", lambda: plan.binding),
            ("score", lambda: plan.score),
            ("demonstration", lambda: plan.demonstration),
            ("goal", lambda: {name: pose_to_dict(pose) for name, pose in plan.goal.items()}),
            ("trajectory", trajectory),
            ("candidates", list),
        ],
        fields,
    )
    out["steps"] = [step_document(step, fields, encoded=encoded) for step in plan.steps]
    return out


def plan_json(plan: Plan, fields: Collection[str] | None = None) -> bytes:
    """The document as one line of JSON in UTF-8 (no line break): the text of
    ``dumps_line(plan_document(plan, fields))``, the trajectories written from their
    arrays."""
    return dumps_json(plan_document(plan, fields, encoded=True))


def step_document(
    step: Step, fields: Collection[str] | None = None, *, encoded: bool = False
) -> dict[str, Any]:
    """A step's decision document (or its ``fields``, as :func:`decision_document`) with
    ``"step"``, ``"held"`` and ``"grip"``."""
    return {
        "step": step.number,
        **decision_document(step.decision, fields, encoded=encoded),
        "held": step.held,
        "grip": step.grip,
    }


def plan_trajectory(plan: Plan) -> list[dict[str, Any]]:
    """The whole trajectory as the document's samples ``{"time", "poses"}``.

    The steps' samples one after the other, times running on; each sample holds
    the entities its step moves.
    """
    return [
        sample for times, tracks in plan.pieces() for sample in trajectory_samples(times, tracks)
    ]


def _encoded_plan_trajectory(plan: Plan) -> Any:
    """:func:`plan_trajectory` for :func:`dumps_line`: the JSON text of each step's
    samples (:func:`samples_json`) joined, as an ``orjson.Fragment`` (the samples
    themselves where a step's cannot be written so)."""
    texts = [samples_json(times, tracks) for times, tracks in plan.pieces()]
    if any(text is None for text in texts):
        return plan_trajectory(plan)
    return orjson.Fragment(b"[" + b",".join(text[1:-1] for text in texts) + b"]")  # type: ignore[index]
