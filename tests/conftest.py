"""Shared fixtures of the tests of the paper's method; the builders are in factories.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from factories import place_on_coaster, reaching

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
