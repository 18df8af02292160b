"""imitrec.physics: reproductions executed in MuJoCo, judged on what physics leaves."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imitrec.physics._backend import configure_gl

configure_gl()  # the offscreen OpenGL backend, before MuJoCo's first import
pytest.importorskip("mujoco")

from imitrec.cli import main  # noqa: E402
from imitrec.evaluation.trial_pictures import render_trials  # noqa: E402
from imitrec.method.decision import Decision  # noqa: E402
from imitrec.method.what_to_imitate import WhatToImitate  # noqa: E402
from imitrec.physics import (  # noqa: E402
    JUDGES,
    execute,
    judge_for,
    physical_success,
    run_trial,
)
from imitrec.physics._execute import scene_bodies  # noqa: E402
from imitrec.physics._mjcf import compiled_model  # noqa: E402
from imitrec.poses import compose, inverse, pose_from_xyz_yaw  # noqa: E402
from imitrec.sim import SCENARIOS, TestCase, get_scenario  # noqa: E402
from imitrec.sim.scenario import gripper_holding_at  # noqa: E402
from imitrec.sim.tabletop import COASTER, CUP, TABLE_X, TABLE_Y  # noqa: E402
from imitrec.sim.teacher import Teacher  # noqa: E402

COASTER_SCENARIO = get_scenario("place_on_coaster")


def decision_to(start: np.ndarray, goal: np.ndarray, lifted: bool, seed: int = 0) -> Decision:
    """A hand-made decision: the teacher's smooth path (no wobble) from ``start`` to ``goal``."""
    times, track = Teacher(wobble=0.0).path(start, goal, np.random.default_rng(seed), lifted)
    return Decision(
        method="by hand",
        template="",
        binding={},
        score=0.0,
        demonstration="",
        goal={"gripper": goal},
        times=times,
        trajectory={"gripper": track},
        candidates=[],
    )


def coaster_case(seed: int) -> TestCase:
    return COASTER_SCENARIO.test_case(np.random.default_rng([seed, 77]))


def place_cup_at(case: TestCase, xy, bottom_z: float, lifted: bool = True) -> Decision:
    """Stand the held cup (true grasp) with its bottom at ``bottom_z`` over ``xy``."""
    target = np.array([xy[0], xy[1], bottom_z + CUP.height / 2])
    goal = gripper_holding_at(target, 0.05, case.truth.grasp)
    return decision_to(case.truth.poses["gripper"], goal, lifted)


def cup_pose_goal(case: TestCase, cup: np.ndarray) -> Decision:
    """The decision whose goal puts the held cup at the pose ``cup`` ``(7,)``."""
    goal = compose(cup, inverse(case.truth.grasp))
    return decision_to(case.truth.poses["gripper"], goal, lifted=True)


def towards_table_centre(xy: np.ndarray, distance: float) -> np.ndarray:
    centre = np.array([np.mean(TABLE_X), np.mean(TABLE_Y)])
    direction = centre - xy
    norm = np.linalg.norm(direction)
    direction = direction / norm if norm > 1e-6 else np.array([1.0, 0.0])
    return xy + distance * direction


@pytest.mark.parametrize("seed", range(4))
def test_cup_set_on_the_coaster_settles_as_a_success(seed):
    case = coaster_case(seed)
    coaster = case.truth.poses["coaster"]
    decision = place_cup_at(case, coaster[:2], COASTER.top_z(coaster))
    ok, outcome = run_trial(COASTER_SCENARIO, case, decision)
    assert ok and outcome.released and not outcome.unstable
    cup = outcome.settled["cup"]
    assert np.hypot(*(cup[:2] - coaster[:2])) < 0.01
    assert CUP.bottom_z(cup) == pytest.approx(COASTER.top_z(outcome.settled["coaster"]), abs=0.003)


@pytest.mark.parametrize("seed", range(3))
def test_cup_6_cm_off_the_coaster_fails(seed):
    case = coaster_case(seed)
    coaster = case.truth.poses["coaster"]
    xy = towards_table_centre(coaster[:2], 0.06)
    decision = place_cup_at(case, xy, COASTER.top_z(coaster))
    assert not physical_success(COASTER_SCENARIO, case, decision)
    # the geometric rule (3 cm) agrees
    assert not COASTER_SCENARIO.success(case, decision.goal)


def test_cup_released_tilted_falls_over():
    case = coaster_case(0)
    coaster = case.truth.poses["coaster"]
    tilt = Rotation.from_euler("x", 60, degrees=True)
    lowest = CUP.radius * np.sin(np.deg2rad(60)) + CUP.height / 2 * np.cos(np.deg2rad(60))
    centre = [*coaster[:2], COASTER.top_z(coaster) + lowest + 0.005]
    cup = np.concatenate([centre, tilt.as_quat()])
    ok, outcome = run_trial(COASTER_SCENARIO, case, cup_pose_goal(case, cup))
    assert not ok
    assert np.rad2deg(Rotation.from_quat(outcome.settled["cup"][3:]).magnitude()) > 45


def test_cup_released_upside_down_fails():
    case = coaster_case(1)
    flipped = compose(case.truth.grasp, np.array([0, 0, 0, 1.0, 0, 0, 0]))  # 180 deg about x
    truth = replace(
        case.truth,
        grasp=flipped,
        poses={**case.truth.poses, "cup": compose(case.truth.poses["gripper"], flipped)},
    )
    case = TestCase(case.scene, truth)
    coaster = truth.poses["coaster"]
    cup = np.array([*coaster[:2], COASTER.top_z(coaster) + CUP.height / 2 + 0.002, 1.0, 0, 0, 0])
    ok, outcome = run_trial(COASTER_SCENARIO, case, cup_pose_goal(case, cup))
    assert not ok
    settled = outcome.settled["cup"]
    # it rests on the coaster, upside down: only the upright rule rejects it
    assert np.hypot(*(settled[:2] - outcome.settled["coaster"][:2])) < 0.02
    assert outcome.at_rest("cup")


def test_reach_success_and_a_reach_that_knocks_the_cup():
    scenario = get_scenario("reach_red_cup")
    case = scenario.test_case(np.random.default_rng(5))
    cup = case.truth.poses["red_cup"]
    start = case.truth.poses["gripper"]
    pregrasp = pose_from_xyz_yaw(cup[:3] + [0, 0, scenario.approach_height], 0.0)
    ok, outcome = run_trial(scenario, case, decision_to(start, pregrasp, lifted=False))
    assert ok and not outcome.released
    assert np.linalg.norm(outcome.settled["red_cup"][:3] - cup[:3]) < 0.002
    # a goal 3 cm beside the cup, at its centre's height: within no tolerance, and the
    # fingers sweep through the cup on the way
    through = pose_from_xyz_yaw(cup[:3] + [0.0, 0.03, 0.0], 0.0)
    ok, outcome = run_trial(scenario, case, decision_to(start, through, lifted=False))
    assert not ok
    assert np.linalg.norm(outcome.settled["red_cup"][:3] - cup[:3]) > 0.01


@pytest.mark.slow
def test_physical_success_of_the_papers_decisions():
    pool = COASTER_SCENARIO.demonstration_pool(np.random.default_rng(0))
    model = WhatToImitate().fit(pool)
    results = []
    for t in range(8):
        case = COASTER_SCENARIO.test_case(np.random.default_rng([0, 1, t]))
        decision = model.reproduce(case.scene)
        physical = physical_success(COASTER_SCENARIO, case, decision)
        assert isinstance(physical, bool)
        results.append((physical, COASTER_SCENARIO.success(case, decision.goal)))
    assert sum(p for p, _ in results) >= 6
    assert sum(p == g for p, g in results) >= 6


def test_a_trajectory_with_nan_fails_without_simulating():
    case = coaster_case(0)
    coaster = case.truth.poses["coaster"]
    decision = place_cup_at(case, coaster[:2], COASTER.top_z(coaster))
    decision.trajectory["gripper"][3, 0] = np.nan
    outcome = execute(COASTER_SCENARIO, case, decision)
    assert not outcome.valid
    assert not physical_success(COASTER_SCENARIO, case, decision)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_has_a_judge_and_a_stable_start(name):
    scenario = get_scenario(name)
    assert judge_for(scenario) in JUDGES.values()
    case = scenario.test_case(np.random.default_rng(11))
    start = case.truth.poses["gripper"]
    stay = decision_to(start, start, lifted=False)
    stay = replace(stay, times=np.array([0.0, 0.1]), trajectory={"gripper": np.stack([start] * 2)})
    outcome = execute(scenario, case, stay, release=False)
    assert outcome.valid and not outcome.unstable
    for obj, pose in case.truth.poses.items():
        if obj not in ("gripper", case.truth.held):
            assert np.linalg.norm(outcome.settled[obj][:3] - pose[:3]) < 0.002, obj


def test_models_are_compiled_once_per_layout():
    case = coaster_case(0)
    other = coaster_case(1)
    assert compiled_model(*scene_bodies(COASTER_SCENARIO, case.truth)) is compiled_model(
        *scene_bodies(COASTER_SCENARIO, other.truth)
    )
    no_fork = get_scenario("set_table_no_fork")
    bodies, held = scene_bodies(no_fork, no_fork.test_case(np.random.default_rng(0)).truth)
    assert [b.name for b in bodies] == ["cup", "plate"] and held == "cup"


@pytest.mark.slow
def test_render_trials_writes_pictures(tmp_path):
    pictures = render_trials("place_on_coaster", tmp_path, seed=0, n=1)
    assert len(pictures) == 1
    for path in pictures[0]:
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "physics_place_on_coaster_paper_1_settled.png",
        "physics_place_on_coaster_paper_1_start.png",
    ]


def test_a_cup_set_beyond_the_tables_edge_falls():
    """The table top has its real extent: no contact beyond its edge (a plane would
    hold the cup up in the air beside the table)."""
    case = coaster_case(0)
    table = case.truth.table_z
    beyond = np.array([np.mean(TABLE_X), TABLE_Y[0] - 0.08])  # 8 cm past the right edge
    _, outcome = run_trial(COASTER_SCENARIO, case, place_cup_at(case, beyond, table + 0.002))
    assert outcome.settled["cup"][2] < table - 0.3
    inside = np.array([np.mean(TABLE_X), TABLE_Y[0] + 0.08])
    _, outcome = run_trial(COASTER_SCENARIO, case, place_cup_at(case, inside, table + 0.002))
    assert CUP.bottom_z(outcome.settled["cup"]) == pytest.approx(table, abs=0.003)


def test_the_camera_frames_every_point():
    from imitrec.physics._render import CAMERA, FOVY, fit_camera

    rng = np.random.default_rng(3)
    for _ in range(20):
        points = rng.uniform([0.3, -0.7, -0.3], [1.0, 0.7, 0.2], size=(30, 3))
        lookat, distance = fit_camera(points, aspect=4 / 3, margin=0.9)
        assert distance >= CAMERA["distance"]
        el = np.radians(CAMERA["elevation"])
        forward = np.array([np.cos(el), 0.0, np.sin(el)])
        rel = points - (lookat - distance * forward)
        depth = rel @ forward
        right, up = np.array([0.0, -1.0, 0.0]), np.cross([0.0, -1.0, 0.0], forward)
        limit = np.tan(np.radians(FOVY) / 2)
        assert (np.abs(rel @ up / depth) <= limit).all()
        assert (np.abs(rel @ right / depth) <= limit * 4 / 3).all()


@pytest.mark.slow
def test_evaluate_physics_through_the_command_line(capsys):
    argv = ["evaluate", "place_on_coaster", "--physics", "--trials", "20", "--demos", "5"]
    assert main([*argv, "--json", "--jobs", "1"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["results"]
    for result in document["results"]:
        assert 0.0 <= result["physical_success_rate"] <= 1.0
        assert result["physical_success_rate"] >= 0.6


PICTURE_JOBS = [("place_on_coaster", "paper"), ("set_table_no_fork", "robust")]


@pytest.mark.slow  # 12 renders and two workers starting MuJoCo (the longest test of the suite)
def test_the_reports_physics_pictures_are_the_same_on_workers(tmp_path):
    """imitrec paper --physics renders its pictures on the workers: the same files as in
    one process."""
    from imitrec.evaluation import report

    alone = report.physics_pictures(PICTURE_JOBS, tmp_path / "one", 0, n_jobs=1)
    shared = report.physics_pictures(PICTURE_JOBS, tmp_path / "two", 0, n_jobs=2)
    assert alone == shared and all(isinstance(v, list) and v for v in alone.values())
    for start, settled in alone[PICTURE_JOBS[1]]:
        assert (tmp_path / "two" / start).is_file() and (tmp_path / "two" / settled).is_file()


def test_where_mujoco_cannot_render_the_report_gives_the_message(tmp_path, monkeypatch):
    from imitrec.evaluation import report

    def no_gl(*args, **kwargs):
        raise RuntimeError("no OpenGL")

    monkeypatch.setattr("imitrec.evaluation.trial_pictures.render_trials", no_gl)
    assert report.physics_pictures(PICTURE_JOBS[:1], tmp_path, 0) == {PICTURE_JOBS[0]: "no OpenGL"}
    assert list(tmp_path.iterdir()) == []
