"""Progress: silent, or a line per tenth where a log is (stderr, else stdout)."""

from __future__ import annotations

import re

from imitrec import progress
from imitrec.progress import announce, progress_bar


def test_lines_when_not_a_terminal(capsys):
    with progress_bar(100, "work", lines=True) as advance:
        for _ in range(100):
            advance(1)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "work: 0/100"
    assert err[-1].startswith("work: 100/100 done in ")
    middle = err[1:-1]
    assert len(middle) == 9  # every tenth, the last one said by the closing line
    for k, line in enumerate(middle, start=1):
        assert re.fullmatch(rf"work: {10 * k}/100 \({10 * k} %\), .* elapsed, about .* left", line)


def test_a_line_every_interval_on_slow_work(capsys, monkeypatch):
    clock = iter(range(0, 10_000, 40))  # 40 s between two calls
    monkeypatch.setattr(progress.time, "perf_counter", lambda: next(clock))
    with progress_bar(1000, "slow", lines=True) as advance:
        advance(1)
        advance(1)
    err = capsys.readouterr().err.splitlines()
    assert err[1].startswith("slow: 1/1000 (0 %), 40 s elapsed")
    assert err[2].startswith("slow: 2/1000 (0 %), 80 s elapsed")
    assert err[-1] == "slow: 2/1000 done in 2.0 min"


def test_silent_without_lines_and_announce(capsys):
    with progress_bar(10, "quiet") as advance:
        advance(10)
    announce("a section")
    assert capsys.readouterr().err == "a section\n"


def test_lines_go_to_stdout_when_only_stderr_is_a_terminal(capsys, monkeypatch):
    """``make demo > log``: the bar on the terminal, the lines in the log."""
    monkeypatch.setattr(progress.sys.stderr, "isatty", lambda: True, raising=False)
    assert progress.log_stream() is progress.sys.stdout
    announce("a section")
    with progress_bar(10, "work", lines=True) as advance:
        advance(10)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "a section"
    assert out[1] == "work: 0/10" and out[-1].startswith("work: 10/10 done in ")


def test_nothing_in_a_terminal_but_the_bar(capsys, monkeypatch):
    monkeypatch.setattr(progress.sys.stderr, "isatty", lambda: True, raising=False)
    monkeypatch.setattr(progress.sys.stdout, "isatty", lambda: True, raising=False)
    assert progress.log_stream() is None
    announce("a section")
    assert capsys.readouterr().out == ""
