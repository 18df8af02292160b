"""Roles bound by properties (:mod:`imitrec.method.property_roles`, ``property_roles``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from factories import (
    FRAME,
    jitter,
    random_gripper_start,
    random_table_pose,
    straight_track,
    write_demonstrations,
    write_scene,
)
from marks import fast_first

from imitrec.cli import main
from imitrec.encoding import decision_document
from imitrec.evaluation.trials import evaluate, subset
from imitrec.explain import role_sentences
from imitrec.method.property_roles import PropertyRule, learn_rules, resolve, with_rule_entities
from imitrec.method.robust import RobustWhatToImitate
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.poses import compose, pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene
from imitrec.sim import get_scenario

REACH = pose_from_xyz_yaw([0.0, 0.0, 0.12])
COLOURS = ("red", "green", "blue")


def block_entities(n_red: int) -> dict[str, Entity]:
    entities = {"gripper": Entity("gripper", "end_effector")}
    for k in range(1, n_red + 1):
        entities[f"red_{k}"] = Entity(f"red_{k}", "object", {"color": "red", "category": "block"})
    for colour in COLOURS[1:]:
        entities[colour] = Entity(colour, "object", {"color": colour, "category": "block"})
    entities["bin"] = Entity("bin", "object", {"category": "bin"})
    return entities


def reach_red_blocks(rng: np.random.Generator, n: int = 5, samples: int = 6) -> DemonstrationSet:
    """Reach 12 cm above the red block: a different red block in each demonstration,
    the green and blue blocks and a bin elsewhere."""
    demos = []
    for d in range(n):
        still = np.ones((samples, 1))
        places = {name: random_table_pose(rng) for name in (f"red_{d + 1}", "green", "blue", "bin")}
        target = places[f"red_{d + 1}"]
        poses = {
            "gripper": straight_track(random_gripper_start(rng), compose(target, REACH), samples)
        }
        poses |= {name: jitter(still * pose, rng, 0.0005) for name, pose in places.items()}
        demos.append(Demonstration(f"demo-{d + 1}", np.linspace(0.0, 2.0, samples), poses))
    return DemonstrationSet("reach_red_block", FRAME, block_entities(n), demos)


def block_scene(rng: np.random.Generator, red: str = "red_new") -> Scene:
    poses = {"gripper": random_gripper_start(rng)}
    poses |= {name: random_table_pose(rng) for name in (red, "green", "blue", "bin")}
    entities = {}
    if red == "red_new":
        entities[red] = Entity(red, "object", {"color": "red", "category": "block"})
    return Scene(FRAME, poses, entities=entities)


# ---------------------------------------------------------------- learning rules


def test_a_rule_is_learnt_where_it_picks_one_present_object_in_every_demonstration():
    demos = reach_red_blocks(np.random.default_rng(0))
    learnt = {rule.name: chosen for rule, chosen in learn_rules(demos)}
    # the red block differs each time; green, blue, bin are the same object every time
    assert learnt["color=red"] == [f"red_{k}" for k in range(1, 6)]
    assert learnt["color=green"] == ["green"] * 5 and learnt["category=bin"] == ["bin"] * 5
    assert "category=block" not in learnt  # three blocks in every demonstration
    # no conjunction where a single condition does
    assert not any("&" in name for name in learnt)
    # the held object is never picked
    assert "color=red" not in {r.name for r, _ in learn_rules(demos, excluded={"red_1"})}


def test_conjunctions_only_where_no_single_condition_picks_one():
    entities = {
        "gripper": Entity("gripper", "end_effector"),
        "red_cup": Entity("red_cup", "object", {"color": "red", "category": "cup"}),
        "red_block": Entity("red_block", "object", {"color": "red", "category": "block"}),
        "blue_cup": Entity("blue_cup", "object", {"color": "blue", "category": "cup"}),
    }
    pose = np.tile(pose_from_xyz_yaw([0.6, 0.0, -0.25]), (2, 1))
    demo = Demonstration("d", np.array([0.0, 1.0]), {n: pose for n in entities})
    demos = DemonstrationSet("a", FRAME, entities, [demo, demo])
    names = [rule.name for rule, _ in learn_rules(demos)]
    assert names == ["category=block", "color=blue", "category=cup&color=red"]
    rule = PropertyRule((("category", "cup"), ("color", "red")))
    assert rule.sentence() == "the object whose category is cup and whose color is red"


def test_resolve_takes_the_one_object_a_rule_picks_in_a_scene():
    rule = PropertyRule((("color", "red"),))
    entities = block_entities(2) | {
        "new": Entity("new", "object", {"color": "red", "category": "block"})
    }
    at = pose_from_xyz_yaw([0.6, 0.0, -0.25])
    assert resolve(rule, {"new": at, "green": at}, entities) == "new"
    assert resolve(rule, {"new": at, "red_1": at}, entities) is None  # two red objects
    assert resolve(rule, {"new": at, "red_1": at}, entities, excluded={"red_1"}) == "new"
    assert resolve(rule, {"green": at}, entities) is None


def test_rule_entities_follow_the_object_picked_in_each_demonstration():
    demos = reach_red_blocks(np.random.default_rng(1))
    rules = learn_rules(demos)
    out = with_rule_entities(demos, rules)
    assert list(out.entities)[: len(demos.entities)] == list(demos.entities)
    assert out.entities["color=red"].properties == {"color": "red"}
    for d, demo in enumerate(out.demonstrations):
        np.testing.assert_array_equal(demo.poses["color=red"], demo.poses[f"red_{d + 1}"])


# ---------------------------------------------------------------- in the method


def test_a_different_red_block_each_time_is_learnt_by_rule_and_found_in_a_new_scene():
    demos = reach_red_blocks(np.random.default_rng(2))
    robust = RobustWhatToImitate().fit(demos)
    rng = np.random.default_rng(3)
    for _ in range(10):
        scene = block_scene(rng)
        decision = robust.reproduce(scene)
        assert (decision.template, decision.binding["X"]) == ("gripper_relative_to_X", "red_new")
        assert decision.rules == {"X": "color=red"}
        goal = compose(scene.poses["red_new"], REACH)
        np.testing.assert_allclose(decision.goal["gripper"][:3], goal[:3], atol=0.01)
        (sentence,) = role_sentences(robust, decision)
        assert sentence.startswith("Role X took red_new by rule (color=red): the object whose")
        document = decision_document(decision)
        assert document["binding"]["X"] == "red_new" and document["rules"] == {"X": "color=red"}
    # without the option no name explains a red block never seen: the robot frame or worse
    plain = RobustWhatToImitate(property_roles=False).fit(demos)
    decision = plain.reproduce(block_scene(np.random.default_rng(3)))
    assert decision.binding.get("X") != "red_new" and not decision.rules


def test_a_binding_by_name_wins_over_the_same_object_by_rule():
    """Where a rule takes the same object in every demonstration it only stands in for the
    name when that object is absent: scenarios whose objects never vary decide exactly as
    without the option, with the same candidates."""
    scenario = get_scenario("reach_red_cup")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    demos = subset(pool, range(5))
    a = RobustWhatToImitate(property_roles=False).fit(demos)
    b = RobustWhatToImitate(property_roles=True).fit(demos)
    # each cup is the same object in every demonstration: its rule is an alias, no entity
    assert b.fitted_.prepared.roles.rules == {} and {
        o: r.name for o, r in b.fitted_.prepared.roles.aliases.items()
    } == {
        "red_cup": "color=red",
        "green_cup": "color=green",
        "blue_cup": "color=blue",
    }
    for t in range(8):
        scene = scenario.test_case(np.random.default_rng([4, t])).scene
        x, y = a.reproduce(scene), b.reproduce(scene)
        assert (x.template, x.binding, x.score, x.demonstration) == (
            y.template,
            y.binding,
            y.score,
            y.demonstration,
        )
        assert not y.rules and len(x.candidates) == len(y.candidates)
        np.testing.assert_array_equal(x.goal["gripper"], y.goal["gripper"])


def test_the_paper_binds_by_name_only_and_its_decisions_have_no_rules():
    demos = reach_red_blocks(np.random.default_rng(2))
    paper = WhatToImitate().fit(demos)
    assert (
        paper.fitted_.prepared.roles.rules == {}
        and "color=red" not in paper.demonstrations_.entities
    )
    decision = paper.reproduce(block_scene(np.random.default_rng(5), red="red_1"))
    assert "rules" not in decision_document(decision)


@pytest.mark.parametrize("name", fast_first(["new_red_cup", "sort_red_block"]))
def test_robust_learns_the_rule_on_the_simulated_scenarios(name):
    """Fails on main (a new instance, a different block each time: no name explains it)."""
    robust = evaluate(name, "robust", [5], trials=30, seed=0).results[0]
    paper = evaluate(name, "paper", [5], trials=30, seed=0).results[0]
    assert robust.success_rate >= 0.95
    assert paper.success_rate < 0.5


def test_explain_through_the_command_line(tmp_path, capsys):
    demos = reach_red_blocks(np.random.default_rng(2))
    demos_path = write_demonstrations(tmp_path / "demos.json", demos)
    scene = write_scene(tmp_path / "scene.json", block_scene(np.random.default_rng(6)))
    assert main(["reproduce", str(demos_path), str(scene), "--method", "robust"]) in (0, None)
    decision = json.loads(capsys.readouterr().out)
    assert decision["binding"]["X"] == "red_new" and decision["rules"] == {"X": "color=red"}
    argv = ["reproduce", str(demos_path), str(scene), "--method", "robust", "--explain"]
    assert main(argv) in (0, None)
    text = " ".join(capsys.readouterr().out.split())
    assert "Role X took red_new by rule (color=red): the object whose color is red" in text
