"""Every docstring parses as numpydoc, so that ``make docs`` (strict) builds.

The same parser the documentation site uses (griffe, from the ``docs`` extra) reads
the whole package; any warning -- a line it cannot place in a section, a parameter
that is not in the signature -- fails here, long before the site is built.
"""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

griffe = pytest.importorskip("griffe")

SRC = Path(__file__).parents[1] / "src"


def _parse_all(obj) -> None:
    if obj.docstring:
        obj.docstring.parsed  # noqa: B018  (parsing is what logs the warnings)
    for member in obj.members.values():
        if not member.is_alias:
            _parse_all(member)


def test_every_docstring_parses_as_numpydoc():
    warnings: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record):
            warnings.append(record.getMessage())

    logger = logging.getLogger("griffe")
    handler = Collect(level=logging.WARNING)
    logger.addHandler(handler)
    try:
        package = griffe.load(
            "imitrec", search_paths=[str(SRC)], docstring_parser="numpy", resolve_aliases=False
        )
        _parse_all(package)
    finally:
        logger.removeHandler(handler)
    assert warnings == [], "docstrings numpydoc cannot parse (put trailing prose in Notes)"
