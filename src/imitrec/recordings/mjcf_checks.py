"""What a MuJoCo model from a recording may ask for, checked before MuJoCo parses it.

A model of a recording is one XML text (the ``model_file`` attribute, a file of
``models/``, ``--model``).  MuJoCo's parser would read other files while parsing --
``<include file>``, ``<asset><model file>`` with ``<attach>``, a ``<flexcomp file>``
-- relative to the current folder: these are refused (files it names only once
compiled, meshes, textures, height fields and skins, are deleted before compiling,
:func:`~.robosuite.model_without_assets`).  Its size is checked before compiling:
bodies (every ``<replicate count>`` multiplying what it holds) and flex points (a
``<flexcomp>``'s ``count``), against :mod:`imitrec.limits`.  A document type
declaration (entities) is refused: nothing expands.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

from ..errors import InputError
from ..files import printable
from ..limits import how_to_raise, limit

#: Elements that make MuJoCo's parser read another file, and why each is refused.
READS_FILES = {
    "include": "<include> reads another file",
    "model": "<model> (with <attach>) reads another model file",
    "attach": "<attach> attaches another model",
}


def _count(text: str | None) -> int:
    """The product of the whole numbers of a ``count`` attribute (``"10 10 1"``); 1 if none."""
    if not text:
        return 1
    product = 1
    for part in text.split():
        try:
            value = int(float(part)) if len(part) <= 20 else 10**20
        except ValueError:
            return 1  # MuJoCo refuses it when parsing
        product *= max(value, 1)
    return product


def check_model_xml(xml: str, source: str, where: str) -> None:
    """Refuse MJCF text that reads other files or is too large to compile at once.

    Raises
    ------
    InputError
        Naming the element and the limit.
    """
    if len(xml) > limit("MODEL_BYTES"):
        raise InputError(
            source, where, f"{len(xml):,} characters of XML, beyond {how_to_raise('MODEL_BYTES')}"
        )
    head = xml[:4096].upper()
    if "<!DOCTYPE" in head or "<!ENTITY" in xml.upper():
        raise InputError(source, where, "the model XML declares a document type (entities)")
    try:
        root = ElementTree.fromstring(xml)
    except ElementTree.ParseError as error:
        raise InputError(source, where, f"cannot read the model XML ({error})") from None
    bodies, points = 0, 0
    stack = [(root, 1)]  # no recursion: nesting may be deep
    while stack:
        node, multiplier = stack.pop()
        tag = node.tag if isinstance(node.tag, str) else ""
        if tag in READS_FILES:
            named = node.get("file") or node.get("model") or ""
            shown = f" ({printable(named)})" if named else ""
            raise InputError(
                source,
                where,
                f"{READS_FILES[tag]}{shown}: a recording's model must be one file "
                "(flatten it, or give --model)",
            )
        if tag == "flexcomp" and node.get("file"):
            shown = printable(node.get("file"))
            raise InputError(source, where, f"<flexcomp file={shown}> reads another file")
        if tag == "replicate":
            multiplier *= _count(node.get("count"))
        elif tag == "body":
            bodies += multiplier
        elif tag in ("flexcomp", "composite"):
            points += multiplier * _count(node.get("count"))
            if tag == "composite":
                bodies += multiplier * _count(node.get("count"))
        if bodies > limit("MODEL_BODIES"):
            raise InputError(
                source,
                where,
                f"the model has more than {limit('MODEL_BODIES'):,} bodies (replicates "
                f"counted), beyond {how_to_raise('MODEL_BODIES')}",
            )
        if points > limit("FLEX_POINTS"):
            raise InputError(
                source,
                where,
                f"the model's flexcomp or composite grids hold {points:,} points, beyond "
                f"{how_to_raise('FLEX_POINTS')}",
            )
        stack.extend((sub, multiplier) for sub in node)
