"""The one exception bad input raises, and how it prints."""

from __future__ import annotations

import re

#: A line of a file as a place (``line 3``, ``line 3 column 7``): like a file name, it is
#: followed by ``": "``, not by the ``"."`` that joins the parts of a path in a document.
_LINE = re.compile(r"line \d+( column \d+)?")


class InputError(ValueError):
    """Bad input: names the file, the place in it, and the problem.

    ``str(error)`` is the single line the command line prints before exiting with
    status 2, ``FILE: where: what`` (``where`` is left out when it is empty).

    ``index`` is set by the batch calls (``reproduce_many``): the 0-based position
    of the bad scene in the batch; None otherwise.  It is not part of the message.
    """

    def __init__(self, source: str, where: str, what: str, index: int | None = None):
        self.source = str(source)
        self.where = where
        self.what = what
        self.index = index
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = [self.source, self.where, self.what]
        return one_line(": ".join(p for p in parts if p))

    def relocated(self, source: str | None = None, prefix: str = "") -> InputError:
        """The same problem, attributed to ``source`` and nested below ``prefix``."""
        where = place(prefix, self.where)
        return InputError(source if source is not None else self.source, where, self.what)


def place(*parts: str) -> str:
    """Where a problem is, from the outside in, as :class:`InputError` prints it.

    The parts of a path inside a document are joined by ``"."``; a line of a file
    (``line 3``, ``line 3 column 7``) is followed by ``": "``, as the file name is:
    ``place("line 3", "poses", "cup")`` is ``"line 3: poses.cup"``, printed as
    ``FILE: line 3: poses.cup: PROBLEM``.  Empty parts are left out.
    """
    out, last = "", ""
    for part in parts:
        if not part:
            continue
        if not out:
            out = part
        else:
            out += (": " if _LINE.fullmatch(last) else ".") + part
        last = part
    return out


def one_line(text: str) -> str:
    """``text`` with every control character and lone surrogate escaped (``\\n``, ``\\ud800``),
    so that it prints as one line on any terminal."""
    if text.isprintable() and not any(0xD800 <= ord(c) < 0xE000 for c in text):
        return text
    out = []
    for char in text:
        code = ord(char)
        if char.isprintable() and not 0xD800 <= code < 0xE000:
            out.append(char)
        elif char == " ":
            out.append(char)
        else:
            out.append(ascii(char)[1:-1])
    return "".join(out)


def printable(text: str, limit: int = 60) -> str:
    """``text`` quoted on one line: control characters and lone surrogates escaped, cut at
    ``limit`` characters."""
    shown = text if len(text) <= limit else text[:limit] + "..."
    return ascii(shown) if string_problem(shown) else repr(shown)


def string_problem(text: str) -> str:
    """Why ``text`` cannot be a name (a control character, a lone surrogate), or ``""``."""
    for char in text:
        code = ord(char)
        if code < 0x20 or 0x7F <= code < 0xA0 or code in (0x2028, 0x2029):
            return f"holds a control character ({char!r})"
        if 0xD800 <= code < 0xE000:
            return f"holds a lone surrogate (U+{code:04X})"
    return ""
