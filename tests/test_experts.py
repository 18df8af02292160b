"""Experts, relevance functions and the rating matrix (Eq. 9); user libraries."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from factories import PLATE, place_scene

from imitrec.errors import InputError
from imitrec.method.experts import (
    Expert,
    ExpertContext,
    Rule,
    default_experts,
    expert_from_dict,
    features_change,
    gripper_moves,
    held_object,
    no_held_object,
    rating_matrix,
)
from imitrec.method.held import HeldDetection
from imitrec.method.library import Library
from imitrec.method.templates import default_templates, instantiate, instantiate_all
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.poses import pose_from_xyz_yaw
from imitrec.scene import Demonstration, DemonstrationSet, Entity

#: The paper's example relevance function (section III-B): true iff some feature of T
#: changes by more than sigma between start and end, and the gripper moved an object.
PAPERS_RULE = {
    "name": "paper",
    "rules": [{"templates": "*", "when": ["held_object", "features_change"]}],
}
#: An expert that recommends everything, to look at candidates the experts reject.
EVERYTHING = Expert("everything", (Rule(None, ()),))


def arrays_of(demos):
    held = HeldDetection().detect(demos)
    effectors = [n for n, e in demos.entities.items() if e.kind == "end_effector"]
    objects = [n for n, e in demos.entities.items() if e.kind == "object"]
    arrays = instantiate_all(default_templates(), effectors, objects, held, demos.frame)
    return arrays, ExpertContext(demos, held)


def candidates_of(demos):
    arrays, context = arrays_of(demos)
    return arrays.candidates(), context


def by_label(candidates, label):
    return next(c for c in candidates if c.label() == label)


def test_the_papers_rule_rejects_a_static_object_however_certain_it_looks(place_demos_with_plate):
    demos = place_demos_with_plate
    candidates, context = candidates_of(demos)
    paper = expert_from_dict(PAPERS_RULE)
    static = by_label(candidates, "object_relative_to_robot(X=plate)")
    moving = by_label(candidates, "gripper_and_held_relative_to_X(X=coaster)")
    assert not paper.recommends(static, context)
    assert paper.recommends(moving, context)

    # The plate never moves, so its pose at the end is known for certain: entropy 0 ...
    everything = WhatToImitate(library=Library(tuple(default_templates()), (EVERYTHING,)))
    scored = everything.fit(demos).score(place_scene(np.random.default_rng(5), with_plate=True))
    for name in ("pos_x(plate)", "pos_y(plate)", "pos_z(plate)", "pos_yaw(plate)"):
        assert scored.entropy[everything.fitted_.features.names.index(name)] == 0.0
    # ... yet no expert recommends it: it is not in Theta.
    model = WhatToImitate().fit(demos)
    labels = [c.label() for c in model.fitted_.theta]
    assert "object_relative_to_robot(X=plate)" not in labels
    assert "gripper_and_held_relative_to_X(X=coaster)" in labels
    row = [c.label() for c in model.fitted_.candidates.all].index(
        "object_relative_to_robot(X=plate)"
    )
    assert not model.fitted_.candidates.rating_matrix[row].any()


def test_the_papers_rule_needs_a_moved_object(reaching_demos):
    candidates, context = arrays_of(reaching_demos)
    paper = expert_from_dict(PAPERS_RULE)
    assert context.held == {"gripper": None}
    matrix = rating_matrix(candidates, [paper, EVERYTHING], context)
    assert matrix.shape == (len(candidates), 2)
    assert not matrix[:, 0].any() and matrix[:, 1].all()


def test_the_rating_matrix_at_once_is_every_experts_recommendation(place_demos_with_plate):
    """Eq. (9) decided for every candidate at once (the shipped conditions' ``many``
    form) is what each expert recommends of each candidate, one at a time; with a
    Python condition among them, that condition is called as ``recommends`` calls it."""
    demos = place_demos_with_plate
    arrays, context = arrays_of(demos)
    candidates = arrays.candidates()
    calls = []

    def python(candidate, context):
        calls.append(candidate.row)
        return candidate.binding.get("X") == "plate"

    experts = [
        *default_experts(),
        Expert("moves", (Rule(None, (gripper_moves(0.05), no_held_object)),)),
        Expert("small", (Rule(None, (features_change(0.001, 1.0),)),)),
        Expert("mine", (Rule(None, (no_held_object,)), Rule(None, (features_change(), python)))),
    ]
    for chosen in (experts[:-1], experts):
        expected = [[e.recommends(c, context) for e in chosen] for c in candidates]
        calls.clear()
        matrix = rating_matrix(arrays, chosen, context)
        np.testing.assert_array_equal(matrix, np.array(expected, dtype=bool))
        assert matrix.any(axis=0).sum() >= 2 and not matrix.all()
    # called once per candidate, in order, where the first rule does not recommend it
    # (the gripper holds the cup) and the condition before it holds
    changing = [c.row for c in candidates if context.changes(c, 0.03, 15.0)]
    assert calls == changing and 0 < len(changing) < len(candidates)


def two_demos(first_end, second_end, start_yaw=0.0, end_yaw=0.0):
    """The gripper moves from the origin to x = first_end (second_end), turning between yaws."""
    entities = {"gripper": Entity("gripper", "end_effector"), "box": Entity("box", "object")}
    demos = []
    for d, x in enumerate((first_end, second_end)):
        gripper = np.stack(
            [pose_from_xyz_yaw([0, 0, 0], start_yaw), pose_from_xyz_yaw([x, 0, 0], end_yaw)]
        )
        box = np.stack([PLATE, PLATE])
        demos.append(Demonstration(f"d{d}", np.array([0.0, 1.0]), {"gripper": gripper, "box": box}))
    return DemonstrationSet("move", "torso", entities, demos)


def test_features_change_against_sigma():
    demos = two_demos(0.0, 0.04)
    candidates, context = candidates_of(demos)
    reach = by_label(candidates, "gripper_relative_to_robot")
    assert features_change(sigma_length=0.03)(reach, context)
    assert not features_change(sigma_length=0.05)(reach, context)
    # angles on the circle: 170 deg -> -170 deg is a change of 20 deg, not 340
    turned = two_demos(0.0, 0.0, np.radians(170), np.radians(-170))
    candidates, context = candidates_of(turned)
    reach = by_label(candidates, "gripper_relative_to_robot")
    assert features_change(sigma_length=1.0, sigma_angle=15.0)(reach, context)
    assert not features_change(sigma_length=1.0, sigma_angle=25.0)(reach, context)


def test_features_change_per_feature_is_the_candidates_own_change(place_demos_with_plate):
    """Decided once per feature, the condition is what each candidate's own start and end
    values give (angles wrapped, a feature never seen changing nothing)."""
    from imitrec.method.features import ANGLE
    from imitrec.poses import wrap_angle

    demos = place_demos_with_plate
    demos.demonstrations[0].poses["plate"][-1] = np.nan  # a feature not seen at one end
    candidates = [
        c
        for t in default_templates()
        for c in instantiate(
            t, ["gripper"], ["cup", "coaster", "plate"], {"gripper": "cup"}, demos.frame
        )
    ]
    for sigma in (0.0, 0.01, 0.03, 0.2):
        context = ExpertContext(demos, {"gripper": "cup"})
        context.prepare(candidates)
        answers = [features_change(sigma, 15.0)(c, context) for c in candidates]
        for candidate, answer in zip(candidates, answers, strict=True):
            start, end, kinds = ExpertContext(demos, {}).start_end(candidate)
            change = end - start
            change[:, kinds == ANGLE] = wrap_angle(change[:, kinds == ANGLE])
            limit = np.where(kinds == ANGLE, np.radians(15.0), sigma)
            assert answer == bool(np.any(np.abs(np.nan_to_num(change)) > limit))
        assert any(answers) and (sigma == 0.0 or not all(answers))


def test_gripper_moves_and_held_object_conditions():
    demos = two_demos(0.0, 0.06)
    candidates, context = candidates_of(demos)
    reach = by_label(candidates, "gripper_relative_to_robot")
    assert gripper_moves(0.05)(reach, context)
    assert not gripper_moves(0.07)(reach, context)
    assert not held_object(reach, context)


def test_the_default_experts_recommend_the_papers_templates(place_demos, reaching_demos):
    assert [e.name for e in default_experts()] == ["moved-object", "reaching", "rearrangement"]
    place = [c.label() for c in WhatToImitate().fit(place_demos).fitted_.theta]
    assert place == [
        "gripper_and_held_relative_to_X(X=coaster)",
        "held_relative_to_X(X=coaster)",
        "gripper_and_held_relative_to_robot",
    ]
    reach = [c.label() for c in WhatToImitate().fit(reaching_demos).fitted_.theta]
    assert "gripper_relative_to_X(X=red)" in reach
    assert "gripper_relative_to_robot" in reach
    assert not any(label.startswith("object_relative_to_robot") for label in reach)


# ------------------------------------------------------------------ user files


def write(path, text):
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_a_user_file_adds_a_template_and_an_expert_with_a_python_rule(
    tmp_path, monkeypatch, reaching_demos
):
    site = tmp_path / "site"  # an installed module: on the path, not beside the experts file
    site.mkdir()
    write(
        site / "colour_rules_for_test.py",
        """
        CALLS = []

        def only_red(candidate, context):
            CALLS.append((type(candidate).__name__, type(context).__name__))
            entity = context.demonstrations.entity(candidate.binding["X"])
            return entity.properties.get("color") == "red"
        """,
    )
    monkeypatch.syspath_prepend(str(site))
    path = write(
        tmp_path / "mine.yaml",
        """
        templates:
          - name: gripper_above_X
            description: where the gripper is over an object, whatever its yaw
            features: ["rel_{x,y,z}(gripper|X)"]
            frames: [X]
        experts:
          - name: colour
            rules:
              - templates: [gripper_above_X]
                when: [no_held_object, "colour_rules_for_test:only_red"]
        """,
    )
    library = Library.default().extended(path)
    assert library.template("gripper_above_X").frames == ("X",)
    assert [e.name for e in library.experts][-1] == "colour"
    model = WhatToImitate(library=library).fit(reaching_demos)
    labels = [c.label() for c in model.fitted_.theta]
    assert "gripper_above_X(X=red)" in labels
    assert "gripper_above_X(X=green)" not in labels and "gripper_above_X(X=blue)" not in labels
    assert "gripper_relative_to_X(X=red)" in labels  # the defaults are still there
    import colour_rules_for_test

    assert ("Candidate", "ExpertContext") in colour_rules_for_test.CALLS
    # replace_defaults keeps only the file's own
    only = write(tmp_path / "only.yaml", path.read_text() + "replace_defaults: true\n")
    model = WhatToImitate(library=Library.default().extended(only)).fit(reaching_demos)
    assert [c.label() for c in model.fitted_.theta] == ["gripper_above_X(X=red)"]


def test_a_user_template_replaces_a_default_of_the_same_name(tmp_path, reaching_demos):
    path = write(
        tmp_path / "mine.json",
        '{"templates": [{"name": "gripper_relative_to_X", "features": ["rel_x(gripper|X)"],'
        ' "frames": ["X"]}]}',
    )
    library = Library.default().extended(path)
    assert len(library.templates) == len(Library.default().templates)
    assert len(library.template("gripper_relative_to_X").features) == 1


#: Bad user files: (YAML text, the expected place and problem after the file name).
BAD_FILES = [
    (
        "experts: [\n  {name: x\n",
        r"line \d+ column \d+: broken YAML",
    ),
    (
        "- just a list\n",
        r"expected a mapping with 'templates' and/or 'experts'",
    ),
    (
        "expert: []\n",
        r"expert: unknown field",
    ),
    (
        "templates: {name: t}\n",
        r"templates: expected a list",
    ),
    (
        "templates: [{features: ['rel_x(gripper|X)'], frames: [X]}]\n",
        r"templates\[0\]: expected a mapping with a 'name'",
    ),
    (
        "templates: [{name: t, frames: [X]}]\n",
        r"templates\[0\]: missing field 'features'",
    ),
    (
        "templates: [{name: t, features: ['rel_x(gripper)'], frames: [X]}]\n",
        r"templates\[0\]: feature 'rel_x\(gripper\)': rel_ needs two roles",
    ),
    (
        "templates: [{name: t, features: ['rel_x(gripper|X)']}]\n",
        r"templates\[0\]: a template needs at least one frame",
    ),
    (
        "experts: [{name: e, rules: [{when: [sometimes]}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when\[0\]: unknown condition 'sometimes'",
    ),
    (
        "experts: [{name: e, rules: [{templates: [nope], when: [held_object]}]}]\n",
        r"experts\[0\]\.rules\[0\]\.templates: unknown template 'nope'",
    ),
    (
        "experts: [{name: e, rules: [held_object]}]\n",
        r"experts\[0\]\.rules\[0\]: expected a mapping",
    ),
    (
        "experts: [{name: e, rules: [{when: held_object}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when: expected a list",
    ),
    (
        "experts: [{name: e, rules: [{templates: gripper_relative_to_X}]}]\n",
        r"experts\[0\]\.rules\[0\]\.templates: expected",
    ),
    (
        "experts: [{name: e, rules: [{when: ['no_such_module_for_imitrec:f']}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when\[0\]: cannot import relevance function",
    ),
    (
        "experts: [{name: e, rules: [{when: [{held_object: {}}]}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when\[0\]: condition 'held_object' takes no options",
    ),
    (
        "experts: [{name: e, rules: [{when: [{features_change: {sigma: 1}}]}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when\[0\]: condition 'features_change': .*sigma",
    ),
    (
        "experts: [{name: e, rules: [{when: [{features_change: {sigma_length: .nan}}]}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when\[0\]: sigma_length must be a finite number",
    ),
    (
        "experts: [{name: e, rules: [{when: [{gripper_moves: {sigma_length: -1}}]}]}]\n",
        r"experts\[0\]\.rules\[0\]\.when\[0\]: sigma_length must not be negative",
    ),
    (
        "experts: [{name: e, rules: []}]\n",
        r"experts\[0\]: expert 'e' has no rules",
    ),
    (
        "experts: [{name: ok, rules: [{when: [held_object]}]},\n"
        "          {name: e, rules: [{templates: [nope]}]}]\n",
        r"experts\[1\]\.rules\[0\]\.templates: unknown template 'nope'",
    ),
    (
        "replace_defaults: true\n"
        "templates: [{name: t, features: ['rel_x(gripper|X)'], frames: [X]}]\n",
        r"the library needs at least one template and one expert",
    ),
]


@pytest.mark.parametrize(("text", "where"), BAD_FILES)
def test_bad_expert_files_name_the_file_and_the_place(tmp_path, text, where):
    path = write(tmp_path / "experts.yaml", text)
    with pytest.raises(InputError, match=rf"^{tmp_path / 'experts.yaml'}: {where}"):
        Library.default().extended(path)


def test_a_missing_expert_file(tmp_path):
    with pytest.raises(InputError, match=r"nowhere\.yaml: no such file"):
        Library.default().extended(tmp_path / "nowhere.yaml")


def test_the_shipped_experts_example_imports_its_function_beside_the_file():
    from pathlib import Path

    from imitrec.files import load_demonstrations, load_scene
    from imitrec.method.library import Library
    from imitrec.method.what_to_imitate import WhatToImitate

    examples = Path(__file__).parents[1] / "examples"
    library = Library.default().extended(examples / "experts" / "near_the_robot.yaml")
    assert "my-lab" in [e.name for e in library.experts]
    demos = load_demonstrations(examples / "place_cup_on_coaster.json")
    method = WhatToImitate(library=library).fit(demos)
    lab = method.fitted_.candidates.expert_names.index("my-lab")
    assert method.fitted_.candidates.rating_matrix[
        :, lab
    ].any()  # the function ran and recommended something
    decision = method.reproduce(load_scene(examples / "scene.json"))
    assert "my-lab" in decision.candidates[0].experts
