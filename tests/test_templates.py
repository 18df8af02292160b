"""Templates: parsing, brace expansion and instantiation on entities."""

from __future__ import annotations

import pytest

from imitrec.method.features import Feature
from imitrec.method.templates import (
    FeatureSpec,
    default_templates,
    expand_braces,
    in_grasped_frames,
    instantiate,
    parse_feature,
    template_from_dict,
)


def template(features, frames, name="t"):
    return template_from_dict({"name": name, "features": features, "frames": frames})


def test_brace_expansion():
    assert expand_braces("rel_{x,y}(a|b)") == ["rel_x(a|b)", "rel_y(a|b)"]
    assert expand_braces("rel_{x, y}({a,b}|c)") == [
        "rel_x(a|c)",
        "rel_x(b|c)",
        "rel_y(a|c)",
        "rel_y(b|c)",
    ]
    assert expand_braces("dist(a|b)") == ["dist(a|b)"]


def test_parse_every_feature_form():
    assert parse_feature("rel_x(gripper|X)") == FeatureSpec("x", "gripper", "X")
    assert parse_feature("rel_yaw( held | X )") == FeatureSpec("yaw", "held", "X")
    assert parse_feature("pos_z(gripper)") == FeatureSpec("z", "gripper", "robot")
    assert parse_feature("dist(held|Y)") == FeatureSpec("dist", "held", "Y")
    assert parse_feature("prop_color(X)") == FeatureSpec("property:color", "X", None)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("rel_q(a|b)", r"unknown pose function 'q'"),
        ("rel_dist(a|b)", r"unknown pose function 'dist'"),
        ("rel_x(a)", r"rel_ needs two roles"),
        ("pos_x(a|b)", r"pos_ takes one role"),
        ("dist(a)", r"dist needs two roles"),
        ("prop_color(a|b)", r"a property takes one role"),
        ("rel_x(a|b", r"cannot read feature"),
        ("relx(a|b)", r"cannot read feature"),
        ("rel_x(a|b|c)", r"cannot read feature"),
        ("", r"cannot read feature"),
    ],
)
def test_bad_feature_syntax(text, message):
    with pytest.raises(ValueError, match=message):
        parse_feature(text)


def test_template_from_dict_expands_and_checks():
    t = template(["rel_{x,y,z,yaw}(gripper|X)", "pos_x(held)"], ["X"])
    assert len(t.features) == 5
    assert t.roles == ("gripper", "X", "held", "robot")
    assert t.free_roles == ("X",)
    assert t.uses_held and t.moves_held
    assert not template(["rel_x(gripper|X)"], ["X"]).uses_held
    with pytest.raises(ValueError, match="at least one frame"):
        template(["rel_x(gripper|X)"], [])
    with pytest.raises(ValueError, match="at least one feature"):
        template([], ["X"])
    with pytest.raises(ValueError, match="unknown pose function"):
        template(["rel_{x,w}(gripper|X)"], ["X"])


def test_the_default_library_has_the_papers_templates():
    names = [t.name for t in default_templates()]
    for name in (
        "gripper_and_held_relative_to_X",  # T0
        "object_relative_to_robot",  # T1
        "gripper_relative_to_X",  # T2
        "gripper_relative_to_robot",  # T3/T4
        "held_relative_to_X_and_Y",  # table setting
    ):
        assert name in names
    t0 = next(t for t in default_templates() if t.name == "gripper_and_held_relative_to_X")
    assert len(t0.features) == 8 and t0.frames == ("X",)


# ------------------------------------------------------------- instantiation

OBJECTS = ["cup", "plate", "fork"]
HELD = {"gripper": "cup"}


def test_free_roles_take_distinct_objects_never_the_held_one():
    t = template(["rel_x(held|X)", "rel_x(held|Y)", "rel_y(X|Y)"], ["X"])  # not symmetric
    candidates = instantiate(t, ["gripper"], OBJECTS, HELD, "torso")
    bindings = [(c.binding["X"], c.binding["Y"]) for c in candidates]
    assert bindings == [("plate", "fork"), ("fork", "plate")]
    for c in candidates:
        assert c.binding["held"] == "cup"
        assert c.dimensions == 3
        assert c.frames == (c.binding["X"],)


def test_the_held_object_is_excluded_even_from_templates_without_held():
    t = template(["rel_{x,y}(gripper|X)"], ["X"])
    candidates = instantiate(t, ["gripper"], OBJECTS, HELD, "torso")
    assert [c.binding["X"] for c in candidates] == ["plate", "fork"]
    assert candidates[0].features == (
        Feature("x", "gripper", "plate"),
        Feature("y", "gripper", "plate"),
    )
    assert candidates[0].label() == "t(X=plate)"
    # nothing held: every object
    free = instantiate(t, ["gripper"], OBJECTS, {"gripper": None}, "torso")
    assert [c.binding["X"] for c in free] == OBJECTS


def test_symmetric_bindings_are_one_candidate():
    t = template(["rel_{x,y}(held|X)", "rel_{x,y}(held|Y)"], ["X", "Y"])
    candidates = instantiate(t, ["gripper"], ["cup", "plate", "fork", "knife"], HELD, "torso")
    pairs = [frozenset((c.binding["X"], c.binding["Y"])) for c in candidates]
    assert len(pairs) == 3 == len(set(pairs))  # {plate, fork}, {plate, knife}, {fork, knife}
    assert all(c.dimensions == 4 for c in candidates)


def test_templates_about_the_held_object_need_one():
    t = template(["rel_x(held|X)"], ["X"])
    assert instantiate(t, ["gripper"], OBJECTS, {"gripper": None}, "torso") == []


def test_robot_role_and_several_end_effectors():
    t = template(["pos_{x,y}(gripper)"], ["robot"])
    candidates = instantiate(t, ["left", "right"], OBJECTS, {}, "base")
    assert [c.binding for c in candidates] == [
        {"gripper": "left", "robot": "base"},
        {"gripper": "right", "robot": "base"},
    ]
    assert candidates[0].frames == ("base",)
    assert candidates[0].features[0] == Feature("x", "left", "base")
    assert candidates[0].label() == "t"


def test_a_grasp_at_the_end_keeps_only_the_grasped_objects_frame():
    library = {t.name: t for t in default_templates()}
    nothing = {"left": None, "right": None}
    candidates = []
    for name in ("gripper_relative_to_X", "gripper_relative_to_X_and_Y",
                 "gripper_relative_to_robot", "object_relative_to_robot"):  # fmt: skip
        candidates += instantiate(library[name], ["left", "right"], OBJECTS, nothing, "torso")
    kept = in_grasped_frames(candidates, {"left": "fork"})
    left = [c for c in kept if c.binding["gripper"] == "left"]
    assert [c.label() for c in left] == ["gripper_relative_to_X(X=fork)"]
    # the other end effector keeps every candidate
    right = [c for c in candidates if c.binding["gripper"] == "right"]
    assert [c for c in kept if c.binding["gripper"] == "right"] == right
    # an object no candidate is framed in (a rule the action's roles do not know) keeps all
    assert in_grasped_frames(candidates, {"left": "red-thing"}) == candidates
    assert in_grasped_frames(candidates, {}) == candidates
