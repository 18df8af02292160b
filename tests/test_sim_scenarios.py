"""The built-in scenarios: interface, protocol, success rules, determinism."""

from dataclasses import replace

import numpy as np
import pytest
from marks import fast_first

from imitrec.errors import InputError
from imitrec.poses import compose, pose_from_xyz_yaw, relative_pose
from imitrec.scene import DemonstrationSet, Scene
from imitrec.sim import SCENARIOS, TestCase, get_scenario
from imitrec.sim.scenario import gripper_holding_at
from imitrec.sim.tabletop import BLOCK, COASTER, CUP, FORK, PLATE, point_in, separated

PAPER = ["place_on_coaster", "reach_red_cup", "set_table", "set_table_no_fork"]
EXTRA = [
    "place_in_robot_frame",
    "align_with_box",
    "distractors",
    "heavy_noise",
    "pour_into_bowl",
    "tilted_insertion",
]
#: Scenarios whose objects vary between demonstrations (tests in test_sim_varying.py).
VARYING = ["mug_on_saucer", "new_red_cup", "sort_red_block"]
#: every scenario, `distractors` (a second of drawing per pool) only in CI (slow): make test
#: checks its layouts and rules in tests of their own
WITHOUT_THE_DISTRACTORS = [
    n if n != "distractors" else pytest.param(n, marks=pytest.mark.slow) for n in PAPER + EXTRA
]
TEMPLATES = {
    "gripper_relative_to_X",
    "gripper_and_held_relative_to_X",
    "held_relative_to_X",
    "gripper_relative_to_X_and_Y",
    "gripper_and_held_relative_to_X_and_Y",
    "held_relative_to_X_and_Y",
    "gripper_relative_to_robot",
    "gripper_and_held_relative_to_robot",
    "object_relative_to_robot",
}


# ---------------------------------------------------------------- hand-made goals


def _cup_at(case: TestCase, xyz, yaw=0.3) -> dict:
    """The goal that puts the held cup's centre at ``xyz``, judged with the true grasp."""
    gripper = gripper_holding_at(np.asarray(xyz, float), yaw, case.truth.grasp)
    return {"gripper": gripper, "cup": compose(gripper, case.truth.grasp)}


def _cup_on_table(case, xy, lift=0.0):
    return _cup_at(case, [xy[0], xy[1], case.truth.table_z + CUP.height / 2 + lift])


def _in_plate(case, x, y):
    return point_in(case.truth.poses["plate"], [x, y, 0.0])[:2]


def _above(pose, height=0.12, dx=0.0):
    return {"gripper": pose_from_xyz_yaw(pose[:3] + [dx, 0.0, height], 0.1)}


def _coaster_goals(case):
    coaster = case.truth.poses["coaster"]
    z = COASTER.top_z(coaster) + CUP.height / 2
    right = [_cup_at(case, [*coaster[:2], z])]
    wrong = [
        _cup_at(case, [coaster[0] + 0.06, coaster[1], z]),
        _cup_at(case, [coaster[0], coaster[1] - 0.04, z]),
        _cup_at(case, [*coaster[:2], z + 0.04]),
    ]
    flipped = _cup_at(case, [*coaster[:2], z])["gripper"].copy()
    flipped[3:] = [1.0, 0.0, 0.0, 0.0]  # the gripper turned by 180 degrees about x
    wrong.append({"gripper": flipped})
    return right, wrong


def _reach_goals(case):
    red, green = case.truth.poses["red_cup"], case.truth.poses["green_cup"]
    right = [_above(red), _above(red, 0.14, 0.02)]
    wrong = [_above(green), _above(red, 0.17), _above(red, 0.12, 0.04), _above(red, 0.0)]
    return right, wrong


def _set_table_goals(case):
    right = [_cup_on_table(case, _in_plate(case, 0.0, -0.18))]
    right.append(_cup_on_table(case, _in_plate(case, 0.05, -0.12)))
    wrong = [
        _cup_on_table(case, _in_plate(case, 0.0, 0.18)),  # on the fork's side
        _cup_on_table(case, _in_plate(case, 0.0, -0.18), lift=0.04),  # in the air
        _cup_on_table(case, _in_plate(case, 0.10, -0.18)),  # too far along the plate
        _cup_on_table(case, _in_plate(case, 0.0, -0.30)),  # too far from the plate
        _cup_on_table(case, _in_plate(case, 0.0, 0.0)),  # on the plate
    ]
    return right, wrong


def _no_fork_goals(case):
    right = [_cup_on_table(case, _in_plate(case, 0.0, side * 0.18)) for side in (1, -1)]
    wrong = [
        _cup_on_table(case, _in_plate(case, 0.0, 0.0)),
        _cup_on_table(case, _in_plate(case, 0.0, 0.30)),
        _cup_on_table(case, _in_plate(case, 0.0, -0.18), lift=0.04),
    ]
    return right, wrong


def _robot_frame_goals(case):
    point = np.array([0.55, -0.45, -0.12])
    right = [_cup_at(case, point), _cup_at(case, point + [0.015, 0.015, 0.0])]
    wrong = [_cup_at(case, point + [0.0, 0.05, 0.0]), _cup_at(case, point + [0, 0, 0.04])]
    return right, wrong


def _box_goals(case):
    box = case.truth.poses["box"]
    right = [_cup_on_table(case, point_in(box, [0.15, 0.0, 0.0])[:2])]
    wrong = [
        _cup_on_table(case, point_in(box, [-0.15, 0.0, 0.0])[:2]),  # the wrong end
        _cup_on_table(case, point_in(box, [0.0, 0.15, 0.0])[:2]),  # beside it
        _cup_on_table(case, point_in(box, [0.15, 0.0, 0.0])[:2], lift=0.04),
    ]
    return right, wrong


def _distractor_goals(case):
    red = case.truth.poses["red_cup"]
    right = [_above(red)]
    wrong = [_above(case.truth.poses[name]) for name in ("green_cup", "red_block_1", "blue_cup")]
    return right, wrong


def _pour_goals(case):
    """Tilted towards the robot's right over the bowl: right; upright, towards the left,
    or over the bowl's rim: wrong."""
    from scipy.spatial.transform import Rotation

    from imitrec.sim.tilt import BOWL, gripper_for_held

    bowl, grasp = case.truth.poses["bowl"], case.truth.grasp
    mouth = np.array([bowl[0], bowl[1], BOWL.top_z(bowl) + 0.05])
    top = [0.0, 0.0, CUP.height / 2]

    def at(rotation, point=mouth):
        return {"gripper": gripper_for_held(rotation, point, top, grasp)}

    right = [at(Rotation.from_euler("zx", [40, 110], degrees=True))]  # twisted about its axis
    wrong = [
        at(Rotation.identity()),  # upright: nothing is poured
        at(Rotation.from_euler("x", -110, degrees=True)),  # towards the robot's left
        at(Rotation.from_euler("xz", [110, -60], degrees=True)),  # 60 degrees off the side
        at(Rotation.from_euler("x", 110, degrees=True), mouth + [0.07, 0.0, 0.0]),  # the rim
    ]
    return right, wrong


def _insertion_goals(case):
    """Along the hole's axis: right; upright at the same point, or 2 cm off: wrong."""
    from scipy.spatial.transform import Rotation

    from imitrec.sim.tilt import PEG, gripper_for_held

    scenario = get_scenario("tilted_insertion")
    rotation, bottom = scenario.hole(case.truth.poses["holder"])
    grasp, end = case.truth.grasp, [0.0, 0.0, -PEG.height / 2]
    twisted = rotation * Rotation.from_euler("z", 25, degrees=True)
    right = [{"gripper": gripper_for_held(twisted, bottom, end, grasp)}]
    wrong = [
        {"gripper": gripper_for_held(Rotation.identity(), bottom, end, grasp)},
        {"gripper": gripper_for_held(rotation, bottom + [0.0, 0.02, 0.0], end, grasp)},
    ]
    return right, wrong


GOALS = {
    "pour_into_bowl": _pour_goals,
    "tilted_insertion": _insertion_goals,
    "place_on_coaster": _coaster_goals,
    "heavy_noise": _coaster_goals,
    "reach_red_cup": _reach_goals,
    "set_table": _set_table_goals,
    "set_table_no_fork": _no_fork_goals,
    "place_in_robot_frame": _robot_frame_goals,
    "align_with_box": _box_goals,
    "distractors": _distractor_goals,
}


# ---------------------------------------------------------------- the registry


def test_registry_holds_every_scenario_in_order():
    assert list(SCENARIOS) == PAPER + EXTRA + VARYING
    for name, scenario in SCENARIOS.items():
        assert get_scenario(name) is scenario and scenario.name == name


def test_unknown_scenario():
    with pytest.raises(InputError, match=r"unknown scenario 'nope' \(known: place_on_coaster, "):
        get_scenario("nope")
    try:
        get_scenario("nope")
    except InputError as error:
        assert error.source == "<scenario>" and error.where == ""


@pytest.mark.parametrize("name", PAPER + EXTRA)
def test_interface(name):
    scenario = get_scenario(name)
    assert scenario.frame == "torso"
    assert isinstance(scenario.description, str) and scenario.description
    assert scenario.pool_size == (12 if name.startswith("set_table") else 10)
    assert max(scenario.demo_counts) <= scenario.pool_size
    template, binding = scenario.oracle
    assert template in TEMPLATES
    assert binding["gripper"] == "gripper"
    assert set(binding.values()) <= set(scenario.entities)
    assert set(scenario.paper_success) <= set(scenario.demo_counts)
    assert all(0 < v < 1 for v in scenario.paper_success.values())


def test_paper_figures():
    assert get_scenario("place_on_coaster").paper_success == {5: 0.758, 10: 0.936}
    assert get_scenario("reach_red_cup").paper_success == {5: 0.74, 10: 0.888}
    assert get_scenario("set_table").paper_success == {5: 0.65, 12: 0.96}
    assert get_scenario("set_table_no_fork").paper_success == {12: 0.82}
    assert get_scenario("set_table").demo_counts == tuple(range(5, 13))
    assert get_scenario("place_on_coaster").oracle == (
        "gripper_and_held_relative_to_X",
        {"gripper": "gripper", "held": "cup", "X": "coaster"},
    )
    # the success rule's frame; the fork's side is the oracle's context
    assert get_scenario("set_table").oracle == (
        "held_relative_to_X",
        {"gripper": "gripper", "held": "cup", "X": "plate"},
    )


# ---------------------------------------------------------------- demonstrations


@pytest.mark.parametrize("name", WITHOUT_THE_DISTRACTORS)
def test_pool_structure(name):
    scenario = get_scenario(name)
    pool, truths = scenario.demonstration_pool(np.random.default_rng(1), return_truth=True)
    assert isinstance(pool, DemonstrationSet)
    assert pool.frame == "torso" and pool.action == name
    assert list(pool.entities) == list(scenario.entities)
    assert [d.name for d in pool.demonstrations] == [
        f"demo-{i:02d}" for i in range(1, scenario.pool_size + 1)
    ]
    for demo, truth in zip(pool.demonstrations, truths, strict=True):
        assert 3.0 - 1e-9 <= demo.times[-1] <= 5.0 + 1e-9
        assert np.diff(demo.times) == pytest.approx(np.full(len(demo.times) - 1, 0.1))
        assert set(demo.poses) == set(pool.entities)
        for track in demo.poses.values():
            assert track.shape == (len(demo.times), 7) and np.isfinite(track).all()
        # the truth: static objects stay put, the held object moves with the gripper
        held = truth.case.truth.held
        for entity, track in truth.poses.items():
            if entity == "gripper":
                assert np.linalg.norm(track[-1, :3] - track[0, :3]) > 0.01
            elif entity == held:
                relative = relative_pose(track, truth.poses["gripper"])
                assert relative == pytest.approx(np.tile(relative[0], (len(track), 1)), abs=1e-9)
            else:
                assert track == pytest.approx(np.tile(track[0], (len(track), 1)), abs=0)
        assert held == scenario.oracle[1].get("held")


@pytest.mark.parametrize("seeds", fast_first([1, 5]))  # pools: make test one, CI five
@pytest.mark.parametrize("name", PAPER + EXTRA)
def test_the_teacher_satisfies_its_own_rule(name, seeds):
    scenario = get_scenario(name)
    for seed in range(seeds):
        _, truths = scenario.demonstration_pool(np.random.default_rng(seed), return_truth=True)
        for truth in truths:
            assert scenario.success(truth.case, truth.goal), (seed, truth.name)
            # the observed start of the demonstration is its first sample
            assert isinstance(truth.case.scene, Scene)


def test_pool_is_deterministic_and_prefix_stable():
    scenario = get_scenario("set_table")
    a = scenario.demonstration_pool(np.random.default_rng(7))
    b = scenario.demonstration_pool(np.random.default_rng(7))
    c = scenario.demonstration_pool(np.random.default_rng(8))
    small = replace(scenario, pool_size=5).demonstration_pool(np.random.default_rng(7))
    for demo_a, demo_b, demo_c in zip(
        a.demonstrations, b.demonstrations, c.demonstrations, strict=True
    ):
        for entity in demo_a.poses:
            assert np.array_equal(demo_a.poses[entity], demo_b.poses[entity])
        assert not np.array_equal(demo_a.poses["plate"][0], demo_c.poses["plate"][0])
    for demo_a, demo_s in zip(a.demonstrations, small.demonstrations, strict=False):
        assert np.array_equal(demo_a.poses["cup"], demo_s.poses["cup"])


def test_test_cases_are_deterministic():
    scenario = get_scenario("distractors")
    first = scenario.test_cases(np.random.default_rng(9), 3)
    again = scenario.test_cases(np.random.default_rng(9), 3)
    for x, y in zip(first, again, strict=True):
        assert x.scene.poses.keys() == y.scene.poses.keys()
        for name in x.scene.poses:
            assert np.array_equal(x.scene.poses[name], y.scene.poses[name])
            assert np.array_equal(x.truth.poses[name], y.truth.poses[name])


def _true_starts(scenario, entity, pools=10, cases=300):
    demo = []
    for seed in range(pools):
        _, truths = scenario.demonstration_pool(np.random.default_rng(seed), return_truth=True)
        demo += [t.case.truth.poses[entity] for t in truths]
    tests = [c.truth.poses[entity] for c in scenario.test_cases(np.random.default_rng(99), cases)]
    return np.array(demo), np.array(tests)


@pytest.mark.parametrize(
    "name, entity",
    [
        ("place_on_coaster", "coaster"),
        ("place_on_coaster", "gripper"),
        ("reach_red_cup", "red_cup"),
        ("reach_red_cup", "gripper"),
        ("set_table", "plate"),
        ("align_with_box", "box"),
    ],
)
@pytest.mark.parametrize(("pools", "cases"), fast_first([(4, 100), (10, 300)]))
def test_demonstrations_vary_less_than_tests(name, entity, pools, cases):
    demo, tests = _true_starts(get_scenario(name), entity, pools, cases)
    assert (demo[:, :2].std(axis=0) < tests[:, :2].std(axis=0)).all()
    assert (np.ptp(demo[:, :2], axis=0) < np.ptp(tests[:, :2], axis=0)).all()


@pytest.mark.parametrize(("pools", "cases"), fast_first([(4, 100), (10, 300)]))
def test_demonstration_ranges_and_table_height(pools, cases):
    coaster, tests = _true_starts(get_scenario("place_on_coaster"), "coaster", pools, cases)
    assert coaster[:, 0].min() >= 0.55 and coaster[:, 0].max() <= 0.75
    assert np.abs(coaster[:, 1]).max() <= 0.20
    assert coaster[:, 2] == pytest.approx(-0.25 + 0.0025)
    table = np.array(
        [
            c.truth.table_z
            for c in get_scenario("reach_red_cup").test_cases(np.random.default_rng(3), cases)
        ]
    )
    assert table.min() >= -0.30 and table.max() <= -0.20 and table.std() > 0.02


def test_reach_fixed_cups_only_differ_by_noise():
    scenario = get_scenario("reach_red_cup")
    pool, truths = scenario.demonstration_pool(np.random.default_rng(2), return_truth=True)
    for name, xy in (("green_cup", (0.80, 0.28)), ("blue_cup", (0.80, -0.28))):
        true = np.array([t.case.truth.poses[name] for t in truths])
        assert true[:, :2] == pytest.approx(np.tile(xy, (10, 1)))
        observed = np.array([d.poses[name][0] for d in pool.demonstrations])
        assert 0.0 < np.abs(observed[:, :2] - xy).max() < 0.015


def test_reach_test_cups_apart_and_on_the_table():
    scenario = get_scenario("reach_red_cup")
    for case in scenario.test_cases(np.random.default_rng(4), 200):
        cups = np.array([case.truth.poses[n][:2] for n in ("red_cup", "green_cup", "blue_cup")])
        distances = np.linalg.norm(cups[:, None] - cups[None], axis=-1)[np.triu_indices(3, 1)]
        assert distances.min() >= 0.12
        assert cups[:, 0].min() >= 0.45 + 0.04 and cups[:, 0].max() <= 0.85 - 0.04


def test_distractor_layouts_do_not_overlap():
    scenario = get_scenario("distractors")
    assert len(scenario.entities) == 22
    for case in scenario.test_cases(np.random.default_rng(5), 10):
        poses = case.truth.poses
        names = [n for n in poses if n not in ("gripper",)]
        assert len(names) == 21
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                outline_a = (CUP if "cup" in a else BLOCK).outline(poses[a])
                outline_b = (CUP if "cup" in b else BLOCK).outline(poses[b])
                assert separated(outline_a, outline_b, 0.009), (a, b)
        red = poses["red_cup"][:2]
        for name in names:
            if name.endswith("_cup") and name != "red_cup":
                assert np.linalg.norm(poses[name][:2] - red) >= 0.12


def test_set_table_fork_sides():
    scenario = get_scenario("set_table")
    _, truths = scenario.demonstration_pool(np.random.default_rng(6), return_truth=True)
    sides = [
        np.sign(relative_pose(t.case.truth.poses["fork"], t.case.truth.poses["plate"])[1])
        for t in truths
    ]
    assert sides == [1, -1] * 6
    for truth in truths:
        cup = relative_pose(truth.goal["cup"], truth.case.truth.poses["plate"])
        fork = relative_pose(truth.case.truth.poses["fork"], truth.case.truth.poses["plate"])
        assert np.sign(cup[1]) == -np.sign(fork[1])
        assert 0.15 <= abs(fork[1]) <= 0.17 and 0.165 <= abs(cup[1]) <= 0.195
    for case in scenario.test_cases(np.random.default_rng(7), 100):
        fork = relative_pose(case.truth.poses["fork"], case.truth.poses["plate"])
        assert fork[1] > 0.14
        assert separated(
            PLATE.outline(case.truth.poses["plate"]), FORK.outline(case.truth.poses["fork"])
        )


def test_set_table_no_fork_shares_the_demonstrations_and_drops_the_fork():
    with_fork = get_scenario("set_table").demonstration_pool(np.random.default_rng(3))
    without = get_scenario("set_table_no_fork").demonstration_pool(np.random.default_rng(3))
    assert "fork" in without.entities
    for a, b in zip(with_fork.demonstrations, without.demonstrations, strict=True):
        for name in a.poses:
            assert np.array_equal(a.poses[name], b.poses[name])
    for case in get_scenario("set_table_no_fork").test_cases(np.random.default_rng(3), 20):
        assert "fork" not in case.scene.poses and "fork" not in case.truth.poses
        assert set(case.scene.poses) == {"gripper", "cup", "plate"}


@pytest.mark.parametrize("name", ["place_on_coaster", "set_table", "align_with_box"])
def test_held_cup_starts_in_the_gripper_above_the_table(name):
    scenario = get_scenario(name)
    for case in scenario.test_cases(np.random.default_rng(8), 100):
        truth = case.truth
        assert truth.held == "cup"
        assert CUP.bottom_z(truth.poses["cup"]) >= truth.table_z + 0.03
        observed = relative_pose(case.scene.poses["cup"], case.scene.poses["gripper"])
        assert np.linalg.norm(observed[:3] - truth.grasp[:3]) < 0.03


# ---------------------------------------------------------------- success rules


@pytest.mark.parametrize("cases", fast_first([15, 60]))  # make test 15 cases, CI 60
@pytest.mark.parametrize("name", PAPER + EXTRA)
def test_success_rule_accepts_right_goals_and_rejects_wrong_ones(name, cases):
    scenario = get_scenario(name)
    for case in scenario.test_cases(np.random.default_rng(10), cases):
        assert case.scene.frame == "torso" and "torso" not in case.scene.poses
        right, wrong = GOALS[name](case)
        for k, goal in enumerate(right):
            assert scenario.success(case, goal) is True, ("right", k)
        for k, goal in enumerate(wrong):
            assert scenario.success(case, goal) is False, ("wrong", k)


@pytest.mark.parametrize("name", WITHOUT_THE_DISTRACTORS)
def test_success_many_judges_as_case_by_case(name):
    """A batch of right, wrong, shifted and broken goals (cases with and without
    every object mixed) is judged as ``success`` judges each alone."""
    scenario = get_scenario(name)
    rng = np.random.default_rng(15)
    cases, goals = [], []
    for case in scenario.test_cases(np.random.default_rng(10), 15):
        right, wrong = GOALS[name](case)
        for goal in [*right, *wrong]:
            moved = np.r_[rng.normal(0, 0.02, 3), np.zeros(4)]
            shifted = dict(goal, gripper=goal["gripper"] + moved)
            cases += [case, case]
            goals += [goal, shifted]
    cases += cases[:2]
    goals += [{"gripper": np.full(7, np.nan)}, {"gripper": np.array([0.6, 0, 0, 0, 0, 0, 0.0])}]
    alone = [scenario.success(case, goal) for case, goal in zip(cases, goals, strict=True)]
    batch = scenario.success_many(cases, goals)
    assert batch.dtype == bool and batch.tolist() == alone
    assert 0 < sum(alone) < len(alone)


def test_success_uses_the_true_grasp_and_ignores_the_held_estimate():
    scenario = get_scenario("place_on_coaster")
    case = scenario.test_case(np.random.default_rng(11))
    right, _ = _coaster_goals(case)
    goal = dict(right[0])
    goal["cup"] = pose_from_xyz_yaw([9.0, 9.0, 9.0])  # the robot's own (wrong) estimate
    assert scenario.success(case, goal)
    # a gripper goal that would be right only with a very different grasp fails
    shifted = replace(case.truth, grasp=pose_from_xyz_yaw([0.06, 0.0, -0.07]))
    assert not scenario.success(TestCase(case.scene, shifted), goal)


def test_robot_using_its_observations_succeeds_on_the_coaster():
    scenario = get_scenario("place_on_coaster")
    for case in scenario.test_cases(np.random.default_rng(12), 200):
        seen = case.scene.poses
        grasp = relative_pose(seen["cup"], seen["gripper"])
        target = [*seen["coaster"][:2], seen["coaster"][2] + COASTER.height / 2 + CUP.height / 2]
        goal = {"gripper": gripper_holding_at(np.asarray(target), 0.0, grasp)}
        assert scenario.success(case, goal)


def test_success_with_broken_goals():
    scenario = get_scenario("reach_red_cup")
    case = scenario.test_case(np.random.default_rng(13))
    assert scenario.success(case, {"gripper": np.full(7, np.nan)}) is False
    assert scenario.success(case, {"gripper": np.array([0.6, 0, 0, 0, 0, 0, 0.0])}) is False
    with pytest.raises(InputError, match="no pose for the end effector"):
        scenario.success(case, {"cup": np.zeros(7)})


def test_table_height_matters_for_placing():
    scenario = get_scenario("set_table")
    case = scenario.test_case(np.random.default_rng(14))
    xy = _in_plate(case, 0.0, -0.18)
    # a goal made for the demonstrations' table height fails on a table 4 cm from it
    goal = _cup_at(case, [xy[0], xy[1], -0.25 + CUP.height / 2])
    for table_z, expected in ((-0.29, False), (-0.26, True), (-0.24, True), (-0.21, False)):
        moved = replace(case.truth, table_z=table_z)
        assert scenario.success(TestCase(case.scene, moved), goal) is expected


def test_set_table_test_gripper_starts_as_in_the_demonstrations():
    # the paper varies only the objects and the table height in this experiment
    for case in get_scenario("set_table").test_cases(np.random.default_rng(15), 100):
        gripper, table_z = case.truth.poses["gripper"], case.truth.table_z
        assert 0.40 <= gripper[0] <= 0.60 and -0.20 <= gripper[1] <= 0.20
        assert 0.22 <= gripper[2] - table_z <= 0.34
