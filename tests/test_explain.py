"""``--explain``: sentences built from the decision's own numbers, true for every method."""

from __future__ import annotations

import re

import numpy as np
import pytest
from rich.console import Console
from taskfactory import pick_and_place, pick_and_place_scene
from test_cli_reproduce import DEMOS, SCENE, run

from imitrec.evaluation.trials import subset
from imitrec.explain import FALLBACK, decision_sentences, explain_result
from imitrec.files import load_demonstrations, load_scene
from imitrec.methods import make_method
from imitrec.poses import relative_pose
from imitrec.sim import get_scenario
from imitrec.task import Task


def explained(estimator, result, scene) -> str:
    console = Console(width=400, record=True, file=open("/dev/null", "w"))  # noqa: SIM115
    explain_result(estimator, result, scene, console)
    return console.export_text()


@pytest.fixture(scope="module")
def example():
    return load_demonstrations(DEMOS), load_scene(SCENE)


def test_paper_states_the_spread_of_the_chosen_ends_as_the_demonstrations_show_it(example):
    demos, scene = example
    estimator = make_method("paper").fit(demos)
    decision = estimator.reproduce(scene)
    first, second = decision_sentences(estimator, decision)
    # the cup's and the gripper's ends relative to the coaster, measured here from the file
    ends = [
        relative_pose(d.poses[name][-1], d.poses["coaster"][-1])[:3]
        for d in demos.demonstrations
        for name in ("cup",)
    ]
    cup = np.ptp(np.array(ends), axis=0).max()
    stated = float(re.search(r"x, y, z by at most ([0-9.e-]+)", first).group(1))
    assert stated >= cup * 0.99  # the gripper's spread may be the larger
    assert f"Across the {len(demos.demonstrations)} demonstrations" in first
    assert "coaster's frame" in first
    runner_up = decision.candidates[1]
    assert f"against {runner_up.score:.2f} for {runner_up.label()}" in first
    assert second.startswith(f"The goal is the end of {decision.demonstration}, mapped")


def test_the_reason_against_the_runner_up_is_the_larger_part_of_their_difference(example):
    demos, scene = example
    for name in ("paper", "robust"):
        estimator = make_method(name).fit(demos)
        decision = estimator.reproduce(scene)
        one, two = decision.candidates[:2]
        entropy = 2 * (one.log_likelihood - two.log_likelihood)
        features = estimator.alpha * np.log(len(demos.demonstrations))
        features *= one.dimensions - two.dimensions
        first = decision_sentences(estimator, decision)[0]
        if features >= entropy:
            assert f"explains {two.dimensions} features instead of {one.dimensions}" in first
        else:
            assert "less predictable from this start" in first


def test_robust_names_every_demonstration_it_combined_and_how(example):
    demos, scene = example
    estimator = make_method("robust").fit(demos)
    decision = estimator.reproduce(scene)
    second = decision_sentences(estimator, decision)[1]
    assert f"combines {len(decision.goal_sources)} demonstrations" in second
    for name in decision.goal_sources:
        assert name in second
    penalty = decision.goal_penalty
    if penalty is None or penalty == float("inf"):
        assert second.endswith("it is their mean.")
    else:
        assert "ridge regression" in second and f"{penalty:g} per demonstration" in second


def test_a_relation_seen_in_one_demonstration_is_not_called_the_same_every_time():
    scenario = get_scenario("sort_red_block")
    demos = subset(scenario.demonstration_pool(np.random.default_rng(0)), range(8))
    estimator = make_method("paper").fit(demos)
    scene = scenario.test_case(np.random.default_rng(4)).scene
    decision = estimator.reproduce(scene)
    first = decision_sentences(estimator, decision)[0]
    column = {n: i for i, n in enumerate(estimator.fitted_.features.names)}
    cols = [column[f.name] for f in decision.chosen.features]
    seen = int((~np.isnan(estimator.fitted_.features.end_values[:, cols]).any(axis=1)).sum())
    if seen == 1:
        assert first.startswith("Only 1 of the 8 demonstrations")
        assert "same relation every time" not in first
    else:
        assert f"Across the {seen} demonstrations" in first


@pytest.mark.parametrize("method", ["tpgmm", "nearest", "all-features"])
def test_baselines_say_what_they_did_instead_of_an_empty_table(example, method):
    demos, scene = example
    estimator = make_method(method).fit(demos)
    decision = estimator.reproduce(scene)
    text = explained(estimator, decision, scene)
    assert "Candidates for" not in text and "score" not in text
    assert f"{method} has no templates" in text
    assert decision.demonstration in text
    if method == "tpgmm":
        assert "the coaster" in text and "weighs most" in text


def test_the_fallback_mark_is_explained_where_it_is_shown(example):
    demos, scene = example
    for name in ("paper", "robust"):
        estimator = make_method(name).fit(demos)
        decision = estimator.reproduce(scene)
        text = explained(estimator, decision, scene)
        marked = any(f.fallback for c in decision.candidates for f in c.features)
        assert marked == bool(re.search(r"\d\*", text)) == (FALLBACK[:40] in text)


def test_candidate_names_are_shown_whole_on_a_narrow_terminal(capsys):
    code, out, _ = run(capsys, "reproduce", DEMOS, SCENE, "--explain")
    assert code == 0
    assert "gripper_and_held_relative_to_X(X=coaster)" in out
    assert "ridge penalty" not in out and ") m, yaw" not in out
    assert "Lengths are in the file's unit" in out


def test_a_plan_is_explained_step_by_step_with_its_sentences():
    rng = np.random.default_rng(5)
    task = Task(make_method("robust")).fit(pick_and_place(rng))
    scene = pick_and_place_scene(rng)
    plan = task.reproduce(scene)
    text = explained(task, plan, scene)
    assert text.count("Across the ") + text.count("Only ") >= len(plan.steps)
    assert text.count("The goal ") >= len(plan.steps)
    for step in plan.steps:
        assert f"reproducing {step.decision.demonstration}" in text
