"""In-process latency of ``reproduce(scene)`` and ``reproduce_many(scenes)`` (targets:
docs/performance.md).

Every decision of the single-scene benchmarks is read whole -- its trajectory and its
candidate scores, which a decision builds on first use -- so that the figures are what
a robot's loop pays; the batch benchmarks read the goals (what the evaluation and the
JSON Lines path with ``--fields goal`` read).
"""

from __future__ import annotations

import itertools
import json

import pytest
from workloads import paper_task, synthetic_task

from imitrec.encoding import decision_document
from imitrec.methods import make_method

METHODS = ["paper", "robust"]


def decide_whole(estimator, scene):
    decision = estimator.reproduce(scene)
    dict(decision.trajectory)
    list(decision.candidates)
    return decision


@pytest.fixture(scope="module")
def paper_sized():
    return paper_task(demos=10, scenes=200)


@pytest.fixture(scope="module")
def fifty_by_fifty():
    return synthetic_task(objects=50, demos=50, scenes=20)


@pytest.mark.parametrize("method", METHODS)
def test_reproduce_paper_sized(benchmark, paper_sized, method):
    """place_on_coaster, 10 demonstrations, 4 entities; target: median <= 1 ms."""
    demos, scenes = paper_sized
    estimator = make_method(method).fit(demos)
    cycle = itertools.cycle(scenes)
    benchmark.extra_info["target"] = "median <= 1 ms"
    benchmark.pedantic(lambda: decide_whole(estimator, next(cycle)), rounds=600, warmup_rounds=20)


@pytest.mark.parametrize("method", METHODS)
def test_reproduce_50_objects_50_demonstrations(benchmark, fifty_by_fifty, method):
    """50 objects, 50 demonstrations, the default libraries; target: median <= 10 ms."""
    demos, scenes = fifty_by_fifty
    estimator = make_method(method).fit(demos)
    benchmark.extra_info["candidates"] = len(estimator.fitted_.theta)
    benchmark.extra_info["features"] = len(estimator.fitted_.features.features)
    benchmark.extra_info["target"] = "median <= 10 ms"
    cycle = itertools.cycle(scenes)
    benchmark.pedantic(lambda: decide_whole(estimator, next(cycle)), rounds=40, warmup_rounds=2)


@pytest.mark.parametrize("method", METHODS)
def test_reproduce_without_reading_the_trajectory(benchmark, paper_sized, method):
    """What the evaluation pays: the choice and the goal only."""
    demos, scenes = paper_sized
    estimator = make_method(method).fit(demos)
    cycle = itertools.cycle(scenes)
    benchmark.pedantic(lambda: estimator.reproduce(next(cycle)).goal, rounds=600, warmup_rounds=20)


@pytest.mark.parametrize("method", METHODS)
def test_reproduce_many_paper_sized(benchmark, paper_sized, method):
    """1,000 paper-sized scenes in one call; target: <= 100 us a scene (median <= 100 ms)."""
    demos, scenes = paper_sized
    estimator = make_method(method).fit(demos)
    batch = (scenes * 5)[:1000]
    benchmark.extra_info["scenes"] = len(batch)
    benchmark.extra_info["target"] = "median <= 100 ms (100 us a scene)"
    benchmark.pedantic(
        lambda: [d.goal for d in estimator.reproduce_many(batch)], rounds=10, warmup_rounds=1
    )


@pytest.mark.parametrize("method", METHODS)
def test_fit_50_objects_50_demonstrations(benchmark, fifty_by_fifty, method):
    """50 objects, 50 demonstrations, the default libraries; target: median <= 150 ms."""
    demos, _ = fifty_by_fifty
    benchmark.extra_info["target"] = "median <= 150 ms"
    benchmark.pedantic(lambda: make_method(method).fit(demos), rounds=5, warmup_rounds=1)


@pytest.mark.parametrize("method", METHODS)
def test_fit_paper_sized(benchmark, paper_sized, method):
    demos, _ = paper_sized
    benchmark.pedantic(lambda: make_method(method).fit(demos), rounds=20, warmup_rounds=2)


def test_decision_to_json(benchmark, paper_sized):
    """One decision as its JSON line (the trajectory already built): the serialisation cost."""
    demos, scenes = paper_sized
    decision = decide_whole(make_method("paper").fit(demos), scenes[0])
    benchmark(lambda: json.dumps(decision_document(decision), allow_nan=False))
