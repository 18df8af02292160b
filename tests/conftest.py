"""Shared fixtures of the tests of the paper's method; the builders are in factories.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from factories import place_on_coaster, reaching

from imitrec.physics._backend import configure_gl

# MuJoCo reads MUJOCO_GL once, at its first import, which may come from collecting a test
# module (pytest.importorskip("mujoco")): the offscreen backend is chosen before any, or
# the pictures rendered later in the same process fail (GLFW without a display)
configure_gl()

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20140531)


@pytest.fixture
def place_demos():
    """Eight demonstrations of placing the held cup on the coaster."""
    return place_on_coaster(np.random.default_rng(1))


@pytest.fixture
def place_demos_with_plate():
    """The same with a plate that never moves."""
    return place_on_coaster(np.random.default_rng(2), with_plate=True)


@pytest.fixture
def reaching_demos():
    """Eight demonstrations of reaching for the red cup; green and blue never move."""
    return reaching(np.random.default_rng(3))


@pytest.fixture
def example_demos_path() -> Path:
    return EXAMPLES / "place_cup_on_coaster.json"


@pytest.fixture
def example_scene_path() -> Path:
    return EXAMPLES / "scene.json"


# ------------------------------------------------------- hostile input, counted by class


def pytest_collection_modifyitems(items):
    """A fuzz case carries its class (``@pytest.mark.fuzz(klass)``) into its reports."""
    for item in items:
        marker = item.get_closest_marker("fuzz")
        if marker is not None:
            item.user_properties.append(("fuzz", marker.args[0]))


def pytest_terminal_summary(terminalreporter):
    """After a run with fuzz cases: cases handled out of cases tried, by class (issue 15)."""
    tried: dict[str, int] = {}
    handled: dict[str, int] = {}
    for outcome in ("passed", "failed", "error", "xfailed", "xpassed"):
        for report in terminalreporter.stats.get(outcome, []):
            klass = dict(getattr(report, "user_properties", ())).get("fuzz")
            if klass is None or (report.when != "call" and report.outcome != "failed"):
                continue
            tried[klass] = tried.get(klass, 0) + 1
            handled[klass] = handled.get(klass, 0) + (report.outcome == "passed")
    if not tried:
        return
    terminalreporter.section("hostile input: cases handled / tried, by class")
    order = sorted(tried, key=lambda k: (int(k.split()[0]) if k[0].isdigit() else 99, k))
    for klass in order:
        terminalreporter.write_line(f"{handled[klass]:5d} / {tried[klass]:<5d} {klass}")
    total = sum(handled.values()), sum(tried.values())
    terminalreporter.write_line(f"{total[0]:5d} / {total[1]:<5d} all")
