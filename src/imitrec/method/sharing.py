"""Results shared between fits of one demonstrations set while a block is open.

The evaluation fits every method, and every ablation variant, one after another on the
same subset of demonstrations without changing it; what they compute from the set alone
(held objects, grasps, the whole preprocessing stage) need not be computed again.  A
:class:`SharedResults` keeps such results within its :meth:`~SharedResults.block` only,
keyed by the set itself (``is``: the same object, not an equal one) and by settings
compared with ``==``; outside a block it keeps nothing.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


class SharedResults:
    """The last ``size`` results kept within :meth:`block` (blocks may nest).

    Parameters
    ----------
    size : int
        How many results are kept at most (the oldest is dropped first).
    """

    def __init__(self, size: int):
        self.size = size
        self._open = 0
        self._kept: list[tuple[object, Any, Any]] = []

    @contextmanager
    def block(self) -> Iterator[None]:
        """Keep results until the outermost block ends; then forget them."""
        self._open += 1
        try:
            yield
        finally:
            self._open -= 1
            if not self._open:
                self._kept.clear()

    @property
    def active(self) -> bool:
        """True within a block."""
        return self._open > 0

    @property
    def kept(self) -> int:
        """How many results are kept now (0 outside a block)."""
        return len(self._kept)

    def get(self, demonstrations: object, settings: Any = None) -> Any:
        """The result kept for this very set with equal settings, or None."""
        for demos, kept_settings, result in self._kept:
            if demos is demonstrations and kept_settings == settings:
                return result
        return None

    def keep(self, demonstrations: object, settings: Any, result: Any) -> None:
        """Keep ``result`` for the set and settings, within a block (else nothing)."""
        if self._open:
            older = self._kept[max(0, len(self._kept) - self.size + 1) :]
            self._kept = [*older, (demonstrations, settings, result)]
