"""The method end to end (WhatToImitate): outcomes on constructed actions and invariances.

Invariances, each over seeded random cases:

* one rigid motion of the whole world -- every pose of the demonstrations and of the
  scene -- leaves an object-relative decision unchanged (template, binding,
  demonstration, entropies) and moves its goal and trajectory by that motion.  Features
  relative to the robot frame do change, so the cases are built such that the decision
  is object-relative (the target relation is exact, so its entropies are 0, and ties go
  to the earlier, object-relative template); only what must hold is asserted;
* renaming the entities (and the robot frame) changes nothing but the names;
* reordering the demonstrations changes nothing.
"""

from __future__ import annotations

import numpy as np
import pytest
from factories import (
    CUP_ON_COASTER,
    REACH,
    moved_demonstrations,
    moved_scene,
    place_on_coaster,
    place_scene,
    random_motion,
    random_yaw_motion,
    reaching,
    reaching_scene,
    renamed_demonstrations,
    renamed_scene,
    reordered_demonstrations,
)
from marks import fast_few
from scipy.spatial.transform import Rotation

from imitrec.errors import InputError
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.poses import compose, relative_pose
from imitrec.scene import Entity, Scene

CASES = 20
#: make test: the first 5 seeds of each property; CI: all 20
SEEDS = fast_few(range(CASES), 5)


def assert_same_pose(a, b, atol=1e-9):
    np.testing.assert_allclose(a[..., :3], b[..., :3], atol=atol)
    angle = (Rotation.from_quat(a[..., 3:].reshape(-1, 4)).inv()
             * Rotation.from_quat(b[..., 3:].reshape(-1, 4))).magnitude()  # fmt: skip
    assert np.all(angle < atol)


def object_relative(candidate) -> bool:
    return all(f.name.startswith("rel_") for f in candidate.features)


def scores(decision, rename=None, only=None):
    """(template, binding) -> (score, entropies), the binding renamed by ``rename``."""
    rename = rename or {}
    out = {}
    for c in decision.candidates:
        if only is not None and not only(c):
            continue
        binding = tuple(sorted((k, rename.get(v, v)) for k, v in c.binding.items()))
        out[(c.template, binding)] = (c.score, [f.entropy for f in c.features])
    return out


# ------------------------------------------------------------------ outcomes


def test_fit_learns_theta_and_returns_self(place_demos):
    model = WhatToImitate()
    assert model.fit(place_demos) is model
    assert model.held_ == {"gripper": "cup"}
    n, f = len(place_demos.demonstrations), len(model.fitted_.features.features)
    assert (
        model.fitted_.features.start_values.shape
        == model.fitted_.features.end_values.shape
        == (n, f)
    )
    assert model.fitted_.candidates.rating_matrix.shape == (
        len(model.fitted_.candidates.all),
        len(model.fitted_.candidates.expert_names),
    )
    assert len(model.fitted_.theta) == int(model.fitted_.candidates.rating_matrix.any(axis=1).sum())


def test_placing_puts_the_cup_on_the_coaster(place_demos):
    model = WhatToImitate().fit(place_demos)
    for seed in range(5):
        scene = place_scene(np.random.default_rng(100 + seed))
        decision = model.reproduce(scene)
        assert decision.template == "gripper_and_held_relative_to_X"
        assert decision.binding == {"gripper": "gripper", "held": "cup", "X": "coaster"}
        cup_on_coaster = relative_pose(decision.goal["cup"], scene.poses["coaster"])
        assert_same_pose(cup_on_coaster, CUP_ON_COASTER, atol=0.005)
        # the grasp seen in the scene is kept
        grasp = relative_pose(scene.poses["cup"], scene.poses["gripper"])
        assert_same_pose(relative_pose(decision.goal["cup"], decision.goal["gripper"]), grasp)
        # the trajectory starts where the gripper is and ends at the goal
        track = decision.trajectory["gripper"]
        assert_same_pose(track[0], scene.poses["gripper"])
        assert_same_pose(track[-1], decision.goal["gripper"])
        assert decision.times[0] == 0.0 and np.all(np.diff(decision.times) > 0)
        assert_same_pose(decision.trajectory["cup"][-1], decision.goal["cup"])


def test_reaching_goes_for_the_red_cup():
    for seed in range(10):
        rng = np.random.default_rng(200 + seed)
        model = WhatToImitate().fit(reaching(rng))
        scene = reaching_scene(rng)
        decision = model.reproduce(scene)
        assert decision.binding["X"] == "red"
        assert "cup" not in decision.goal and set(decision.goal) == {"gripper"}
        if decision.template == "gripper_relative_to_X":
            reached = relative_pose(decision.goal["gripper"], scene.poses["red"])
            assert_same_pose(reached, REACH, atol=0.005)


def test_an_object_removed_at_test_time_removes_its_candidates(reaching_demos):
    model = WhatToImitate().fit(reaching_demos)
    scene = reaching_scene(np.random.default_rng(7))
    del scene.poses["green"]
    decision = model.reproduce(scene)
    assert decision.binding["X"] == "red"
    assert decision.candidates
    assert all("green" not in c.binding.values() for c in decision.candidates)
    assert any("green" in c.binding.values() for c in model.fitted_.theta)


def test_a_scene_may_declare_objects_the_demonstrations_never_saw(reaching_demos):
    model = WhatToImitate().fit(reaching_demos)
    scene = reaching_scene(np.random.default_rng(7))
    reference = model.reproduce(scene)
    scene.entities["vase"] = Entity("vase", "object")
    scene.poses["vase"] = scene.poses["blue"].copy()
    assert scores(model.reproduce(scene)) == scores(reference)


def test_bad_scenes_raise_input_errors(place_demos):
    model = WhatToImitate().fit(place_demos)
    scene = place_scene(np.random.default_rng(8))
    scene.source = "scene.json"
    with pytest.raises(InputError, match=r"scene\.json: frame: frame 'base' differs .*'torso'"):
        model.reproduce(Scene("base", scene.poses, source="scene.json"))
    stray = Scene("torso", {**scene.poses, "vase": scene.poses["cup"]}, source="scene.json")
    with pytest.raises(InputError, match=r"scene\.json: poses\.vase: unknown entity 'vase'"):
        model.reproduce(stray)
    lonely = Scene("torso", {"gripper": scene.poses["gripper"]}, source="s.jsonl", where="line 2")
    with pytest.raises(
        InputError,
        match=r"s\.jsonl: line 2: poses: no candidate can explain this scene "
        r"\(missing: coaster, cup\)",
    ):
        model.reproduce(lonely)


def test_too_few_demonstrations(place_demos):
    place_demos.demonstrations = place_demos.demonstrations[:1]
    with pytest.raises(InputError, match="too few demonstrations"):
        WhatToImitate().fit(place_demos)


def test_the_public_api():
    from imitrec import WhatToImitate as Exported
    from imitrec import load_demonstrations, load_scene

    assert Exported is WhatToImitate
    assert callable(load_demonstrations) and callable(load_scene)


# ---------------------------------------------------------------- invariances


def check_rigid_motion(demos, scene, motion):
    before = WhatToImitate().fit(demos).reproduce(scene)
    after = (
        WhatToImitate()
        .fit(moved_demonstrations(demos, motion))
        .reproduce(moved_scene(scene, motion))
    )
    assert object_relative(before.chosen)
    assert (after.template, after.binding) == (before.template, before.binding)
    assert after.demonstration == before.demonstration
    assert after.score == pytest.approx(before.score, abs=1e-9)
    np.testing.assert_allclose(
        [f.entropy for f in after.chosen.features],
        [f.entropy for f in before.chosen.features],
        atol=1e-9,
    )
    mine, theirs = scores(before, only=object_relative), scores(after)
    for key, (score, entropies) in mine.items():
        assert theirs[key][0] == pytest.approx(score, abs=1e-9)
        np.testing.assert_allclose(theirs[key][1], entropies, atol=1e-9)
    # goal' = M goal, and the whole trajectory likewise
    assert set(after.goal) == set(before.goal)
    for name, goal in before.goal.items():
        assert_same_pose(after.goal[name], compose(motion, goal))
        assert_same_pose(after.trajectory[name], compose(motion[None], before.trajectory[name]))
    np.testing.assert_allclose(after.times, before.times)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_rigid_motion_about_z_moves_the_placing_goal_with_it(seed):
    rng = np.random.default_rng(1000 + seed)
    check_rigid_motion(place_on_coaster(rng, n=6), place_scene(rng), random_yaw_motion(rng))


@pytest.mark.parametrize("seed", SEEDS)
def test_a_rigid_motion_about_z_moves_the_reaching_goal_with_it(seed):
    rng = np.random.default_rng(2000 + seed)
    check_rigid_motion(reaching(rng, n=6), reaching_scene(rng), random_yaw_motion(rng))


@pytest.mark.parametrize("seed", SEEDS)
def test_object_relative_decisions_survive_a_general_3d_motion(seed):
    # Relations between objects (the pose of one in the frame of another, yaw about
    # the *reference's* z axis) do not see a rotation of the whole world, whatever its
    # axis; only the robot-frame features do, and they do not decide these cases.
    rng = np.random.default_rng(3000 + seed)
    check_rigid_motion(place_on_coaster(rng, n=6), place_scene(rng), random_motion(rng))


@pytest.mark.parametrize("seed", SEEDS)
def test_renaming_entities_changes_nothing_but_names(seed):
    rng = np.random.default_rng(4000 + seed)
    if seed % 2:
        demos, scene = place_on_coaster(rng, n=6), place_scene(rng)
    else:
        demos, scene = reaching(rng, n=6), reaching_scene(rng)
    old = [demos.frame, *demos.entities]
    names = {name: f"thing{k}_{rng.integers(1000)}" for k, name in enumerate(old)}
    before = WhatToImitate().fit(demos).reproduce(scene)
    after = (
        WhatToImitate()
        .fit(renamed_demonstrations(demos, names))
        .reproduce(renamed_scene(scene, names))
    )
    assert after.template == before.template
    assert after.binding == {k: names[v] for k, v in before.binding.items()}
    assert after.demonstration == before.demonstration
    mine, theirs = scores(before, rename=names), scores(after)
    assert mine.keys() == theirs.keys()
    for key, (score, entropies) in mine.items():
        assert theirs[key][0] == pytest.approx(score, abs=1e-9)
        np.testing.assert_allclose(theirs[key][1], entropies, atol=1e-9)
    for name, goal in before.goal.items():
        assert_same_pose(after.goal[names[name]], goal)


@pytest.mark.parametrize("seed", SEEDS)
def test_reordering_demonstrations_changes_nothing(seed):
    rng = np.random.default_rng(5000 + seed)
    if seed % 2:
        demos, scene = place_on_coaster(rng, n=6), place_scene(rng)
    else:
        demos, scene = reaching(rng, n=6), reaching_scene(rng)
    order = rng.permutation(len(demos.demonstrations))
    before = WhatToImitate().fit(demos).reproduce(scene)
    after = WhatToImitate().fit(reordered_demonstrations(demos, order)).reproduce(scene)
    assert (after.template, after.binding) == (before.template, before.binding)
    assert after.demonstration == before.demonstration
    mine, theirs = scores(before), scores(after)
    assert mine.keys() == theirs.keys()
    for key, (score, entropies) in mine.items():
        assert theirs[key][0] == pytest.approx(score, abs=1e-9)
        np.testing.assert_allclose(theirs[key][1], entropies, atol=1e-9)
    for name, goal in before.goal.items():
        assert_same_pose(after.goal[name], goal)


def test_a_demonstration_without_its_frame_at_the_end_is_not_reproduced():
    rng = np.random.default_rng(0)
    demos, scene = place_on_coaster(rng, n=4), place_scene(rng)
    nearest = WhatToImitate().fit(demos).reproduce(scene).demonstration
    next(d for d in demos.demonstrations if d.name == nearest).poses["coaster"][-1] = np.nan
    decision = WhatToImitate().fit(demos).reproduce(scene)
    assert decision.demonstration != nearest
    assert np.isfinite(decision.goal["cup"]).all()


@pytest.mark.parametrize("scenario", ["new_red_cup", "place_on_coaster"])
def test_candidate_scores_bind_each_role_as_binding_in_scene_does(scenario):
    """The parts a candidate's scores share across scenes (made once) give every
    candidate the binding and rules :meth:`binding_in_scene` gives it in the scene --
    the rule-bound ones the scene's object."""
    from imitrec.methods import make_method
    from imitrec.sim import get_scenario

    sim = get_scenario(scenario)
    model = make_method("robust").fit(sim.demonstration_pool(np.random.default_rng(0)))
    for t in range(3):
        scored = model.score(sim.test_case(np.random.default_rng([5, t])).scene)
        scores = model.candidate_scores(scored)
        assert [s.score for s in scores] == scored.beta[scored.ranking].tolist()
        for c, score in zip(scored.ranking.tolist(), scores, strict=True):
            binding, rules = model.fitted_.prepared.roles.binding_in_scene(
                model.fitted_.theta[c], scored.resolved
            )
            assert (score.binding, score.rules) == (binding, rules)
            assert [f.name for f in score.features] == [
                model.fitted_.features.names[i] for i in model.fitted_.features.layout.columns[c]
            ]
