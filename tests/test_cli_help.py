"""``imitrec ... --help`` tells the truth: defaults, brackets, argument names, flags, prose."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from imitrec.cli import main


def _help(capsys, *args: str) -> str:
    assert main([*args, "--help"]) == 0
    out = capsys.readouterr().out
    # one line of prose whatever the terminal's width: drop the boxes, join the lines
    return re.sub(r"\s+", " ", re.sub(r"[│╭╮╰╯─]", " ", out))


@pytest.mark.parametrize("command", ["reproduce", "evaluate", "leave-one-out", "show"])
def test_help_shows_the_shared_defaults(capsys, command):
    text = _help(capsys, command)
    assert "[default: 0.5]" in text  # --alpha
    assert "[default: 0.02]" in text  # --bin-length
    assert "[default: 10]" in text  # --bin-angle
    if command == "leave-one-out":  # compares methods: --methods
        assert "[default: paper,robust,tpgmm]" in text
    else:
        assert "[default: robust]" in text  # --method: robust in every command


def test_help_keeps_brackets_and_names_arguments_plainly(capsys):
    text = _help(capsys, "evaluate")
    assert "(imitrec[sim])" in text
    assert "Usage: imitrec evaluate [OPTIONS] SCENARIO" in text
    assert "{" not in text and "<bool>" not in text
    text = _help(capsys, "reproduce")
    assert "imitrec reproduce [OPTIONS] DEMOS SCENE" in text


def test_docstring_paragraphs_are_not_broken_at_the_source_lines(capsys):
    assert main(["reproduce", "--help"]) == 0
    out = capsys.readouterr().out
    # the docstring breaks after "per line." and after "arrives,": rich must reflow it
    assert re.search(r"per line\. With SCENE", re.sub(r"\s+", " ", out))
    for line in out.splitlines():
        assert not re.match(r"^\s*so one process can serve", line)


def test_help_loads_neither_numpy_nor_matplotlib():
    """``imitrec --help`` stays quick: the method, the drawing and their libraries load
    only when a command runs (a fresh interpreter, so nothing is imported already)."""
    code = (
        "import sys\n"
        "from imitrec.cli import main\n"
        "main(['--help'])\n"
        "print(sorted({'numpy', 'scipy', 'matplotlib'} & set(sys.modules)))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout[-300:] + done.stderr
