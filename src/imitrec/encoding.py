"""JSON text of the documents the commands write by the thousand: decisions and plans.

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
"""

from __future__ import annotations

import math
from typing import Any

import orjson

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

    Raises
    ------
    ValueError
        If the document holds a number that is not finite, naming where
        (``goal.cup.position[0]``).
    TypeError
        For a value JSON cannot hold (orjson's ``JSONEncodeError``).
    """
    text = orjson.dumps(document, option=_OPTIONS)
    # orjson writes NaN and infinities as null: only a document with a null can hold one
    if b"null" in text and not _all_finite(document):
        place = _not_finite(document, "")
        raise ValueError(f"{place or 'the document'}: a number that is not finite")
    return text.decode("utf-8")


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
