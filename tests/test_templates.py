"""Templates: parsing, brace expansion and instantiation on entities."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from imitrec.method.features import Feature, FeatureIndex
from imitrec.method.stages.candidates import added_tilts, in_grasped_frames, with_tilt
from imitrec.method.templates import (
    Candidate,
    FeatureSpec,
    default_templates,
    expand_braces,
    instantiate,
    instantiate_all,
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
    names = ("gripper_relative_to_X", "gripper_relative_to_X_and_Y",
             "gripper_relative_to_robot", "object_relative_to_robot")  # fmt: skip
    arrays = instantiate_all(
        [library[n] for n in names], ["left", "right"], OBJECTS, nothing, "torso"
    )
    candidates = arrays.candidates()
    kept = in_grasped_frames(arrays, {"left": "fork"}).candidates()
    left = [c for c in kept if c.binding["gripper"] == "left"]
    assert [c.label() for c in left] == ["gripper_relative_to_X(X=fork)"]
    # the other end effector keeps every candidate
    right = [c for c in candidates if c.binding["gripper"] == "right"]
    assert [c for c in kept if c.binding["gripper"] == "right"] == right
    # an object no candidate is framed in (a rule the action's roles do not know) keeps all
    assert in_grasped_frames(arrays, {"left": "red-thing"}).candidates() == candidates
    assert in_grasped_frames(arrays, {}).candidates() == candidates


# ---------------------------------------------------- candidates as index arrays


def instantiate_one_by_one(template, end_effectors, objects, held, robot_frame):
    """Instantiation written candidate by candidate, with Feature objects (the reference)."""
    out, seen = [], set()
    for gripper in end_effectors:
        held_object = held.get(gripper)
        if template.uses_held and held_object is None:
            continue
        pool = [o for o in objects if o != held_object]
        for chosen in itertools.permutations(pool, len(template.free_roles)):
            binding = {"gripper": gripper, "robot": robot_frame, "held": held_object}
            binding.update(zip(template.free_roles, chosen, strict=True))
            features = tuple(spec.bind(binding) for spec in template.features)
            key = (frozenset(features), frozenset(binding[r] for r in template.frames))
            if key not in seen:
                seen.add(key)
                used = {role: binding[role] for role in template.roles}
                frames = tuple(binding[r] for r in template.frames)
                out.append(Candidate(template, used, features, frames))
    return out


def tilted_one_by_one(candidate):
    features = list(candidate.features)
    for f in candidate.features:
        if f.function == "yaw":
            for function in ("roll", "pitch"):
                if Feature(function, f.entity, f.reference) not in features:
                    features.append(Feature(function, f.entity, f.reference))
    return tuple(features)


WRITTEN = [  # symmetric, repeated, tilted already, several frames, properties
    (["rel_{x,y,yaw}(held|X)", "rel_{x,y,yaw}(held|Y)"], ["X", "Y"]),
    (["rel_yaw(gripper|X)", "rel_roll(gripper|X)", "rel_yaw(gripper|X)", "dist(X|Y)"], ["X"]),
    (["prop_color(X)", "pos_{z,yaw}(X)", "rel_pitch(Y|X)", "rel_yaw(Y|X)"], ["robot"]),
    (["rel_{x,yaw}(X|Y)", "rel_{x,yaw}(Y|X)", "rel_yaw(Z|X)"], ["X", "Y"]),
    (["pos_{x,yaw}(gripper)"], ["robot"]),
]


@pytest.mark.parametrize("held", [{"left": "cup", "right": None}, {}])
def test_candidates_at_once_are_those_bound_one_by_one(held):
    """Every template's candidates, built as index arrays, are those bound one at a time
    with Feature objects -- the same candidates, features and frames, in the same order,
    the symmetric bindings once -- and their tilt too."""
    templates = [template(f, fr, name=f"t{i}") for i, (f, fr) in enumerate(WRITTEN)]
    templates += default_templates()
    objects = ["cup", "plate", "fork", "knife"]
    arrays = instantiate_all(templates, ["left", "right"], objects, held, "torso")
    expected = [
        c
        for t in templates
        for c in instantiate_one_by_one(t, ["left", "right"], objects, held, "torso")
    ]
    candidates = arrays.candidates()
    assert [(c.label(), c.binding, c.features, c.frames) for c in candidates] == [
        (c.label(), c.binding, c.features, c.frames) for c in expected
    ]
    assert [c.row for c in candidates] == list(range(len(candidates)))
    tilted = with_tilt(arrays).candidates()
    assert [c.features for c in tilted] == [tilted_one_by_one(c) for c in expected]
    assert len({c.features for c in tilted}) > 1


def test_a_feature_is_one_object_per_id_and_ids_sort_as_features():
    index = FeatureIndex(["torso", "gripper", "cup", "a", "B"], ["property:color"])
    rng = np.random.default_rng(0)
    function = rng.integers(0, len(index.functions), 200)
    entity = rng.integers(0, 5, 200)
    reference = np.where(function == index.function["property:color"], -1, rng.integers(0, 5, 200))
    ids = index.ids(function, entity, reference)
    features = index.features(ids)
    assert index.features(ids[::-1]) == features[::-1]
    assert all(a is b for a, b in zip(index.features(ids), features, strict=True))
    assert features[0] == Feature(
        index.functions[function[0]],
        index.entity_names[entity[0]],
        None if reference[0] < 0 else index.entity_names[reference[0]],
    )
    np.testing.assert_array_equal(np.stack(index.parts(ids)), [function, entity, reference])
    assert index.features(index.in_order(np.unique(ids))) == sorted(set(features))


def test_added_tilts_are_the_roll_and_pitch_with_tilt_added_not_a_templates_own():
    own = template(["rel_{x,y,yaw,roll}(held|X)"], ["X"], name="own_roll")
    plain = template(["rel_{x,y,yaw}(held|X)", "rel_{x,yaw}(gripper|X)"], ["X"], name="plain")
    arrays = with_tilt(
        instantiate_all([own, plain], ["gripper"], ["cup", "plate"], {"gripper": "cup"}, "torso")
    )
    added = added_tilts(arrays)
    for c, candidate in enumerate(arrays.candidates()):
        marked = [
            f
            for f, a in zip(candidate.features, added[c][: candidate.dimensions], strict=True)
            if a
        ]
        if candidate.template.name == "own_roll":  # it names a tilt: every feature is its own
            assert marked == []
        else:  # the two tilts of each yaw, nothing else
            assert sorted(f.function for f in marked) == ["pitch", "pitch", "roll", "roll"]
            assert candidate.dimensions - len(marked) == 5
