"""Cases of hostile input handled out of cases tried, by class of issue 15.

Run from the repository: ``python -m tests.fuzz_report`` (add ``-m 'fuzz and not slow'``
to leave out the interruption tests, a minute or two).  It runs every test marked
``fuzz`` -- the corpus of ``tests/test_hostile.py`` and the interruption tests of
``tests/test_interruption.py`` -- and prints the counts at the end (the summary
``tests/conftest.py`` writes after any run with fuzz cases).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).parent


def main(argv: list[str]) -> int:
    selection = argv or ["-m", "fuzz"]
    args = ["-q", "-p", "no:cacheprovider", "-n", "auto", *selection, str(TESTS)]
    return int(pytest.main(args))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
