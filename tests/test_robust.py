"""The improvements of ``--method robust``, one option at a time, off (the paper) and on.

Every option of :class:`~imitrec.method.what_to_imitate.WhatToImitate` is shown doing what its
docstring claims on a small constructed case (hand-computed where the numbers allow),
and shown *not* doing it when switched off -- so that every test can fail:

* ``smoothing`` -- a one-demonstration column of Eq. (6) keeps some entropy;
* ``bin_scale`` -- metres to millimetres changes nothing but the goal's unit;
* ``context_weight`` -- the nearest demonstration has the fork on the test's side;
* ``neighbours`` -- goals averaged within one mode, closer to the truth;
* ``denoise`` -- static tracks constant, held tracks rigid, pushed tracks untouched;
* ``drop_unobserved_yaw`` -- no yaw features for an entity with no orientation;
* ``grasp_prior`` -- the scene's grasp fused with the demonstrations' by precision;
* ``regression`` -- an end that depends on the start is followed, not averaged;
* ``trajectory_smoothing`` -- the teacher's jitter gone from the trajectory, the goal,
  the start and every choice unchanged;
* ``fair_support`` -- a plate seen in two of five demonstrations no longer wins by that;

then the two presets (``robust`` all on, ``paper`` all off) and robust against paper
on the paper's four scenarios.
"""

from __future__ import annotations

import numpy as np
import pytest
from factories import (
    BLUE,
    CUP_ON_COASTER,
    GRASP,
    GREEN,
    place_on_coaster,
    place_scene,
    random_gripper_start,
    random_table_pose,
    reaching,
    reaching_entities,
    reaching_scene,
    straight_track,
)
from marks import fast_first
from scipy.spatial.transform import Rotation

from imitrec.evaluation.trials import evaluate, subset
from imitrec.method.denoising import denoise
from imitrec.method.grasps import GraspPrior, grasp_prior
from imitrec.method.held import HeldDetection
from imitrec.method.histograms import (
    conditional_column,
    conditional_entropy,
    end_bin_labels,
    smoothed_weights,
    weighted_entropy,
)
from imitrec.method.robust import RobustWhatToImitate
from imitrec.method.what_to_imitate import WhatToImitate
from imitrec.methods import make_method
from imitrec.poses import compose, pose_from_xyz_yaw, relative_pose
from imitrec.scene import Demonstration, DemonstrationSet, Entity, Scene
from imitrec.sim import get_scenario

PAPER_SCENARIOS = ["place_on_coaster", "reach_red_cup", "set_table", "set_table_no_fork"]
#: Every improvement option, with its value in the paper and in the robust preset.
OPTIONS = {
    "smoothing": (0.0, 1.0),
    "bin_scale": (None, 0.1),
    "context_weight": (0.0, 1.0),
    "neighbours": (1, None),
    "denoise": (False, True),
    "drop_unobserved_yaw": (False, False),  # measured no gain: robust leaves it off
    "grasp_prior": (False, True),
    "regression": (False, True),
    "round_objects": (False, True),
    "tilt": (False, True),
    "fair_support": (False, True),
    "property_roles": (False, True),
    "grasped_frame": (False, True),
    "released_frame": (False, True),
    "nudges": (False, True),
    "contact_ties": (False, True),
}


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) between the rotations of quaternions ``(..., 4)``."""
    ra = Rotation.from_quat(np.reshape(a, (-1, 4)))
    rb = Rotation.from_quat(np.reshape(b, (-1, 4)))
    return (ra.inv() * rb).magnitude()


def fork_left(demo: Demonstration) -> bool:
    """Whether the fork starts on the plate's left (+y in the plate frame)."""
    return bool(relative_pose(demo.poses["fork"][0], demo.poses["plate"][0])[1] > 0)


# ------------------------------------------------------------------- smoothing


def toy_columns():
    """Three demonstrations, one length feature (bins of 1): starts 0, 1, 2; ends 0, 1, 1."""
    start_bins = np.array([[0.0], [1.0], [2.0]])
    end_bins = np.array([[0.0], [1.0], [1.0]])
    members, fallback = conditional_column(start_bins, end_bins, np.array([0.0]))
    return start_bins, end_bins, members, fallback


def test_smoothing_gives_a_single_demonstration_column_entropy():
    start_bins, end_bins, members, fallback = toy_columns()
    same = end_bin_labels(end_bins)
    valid = np.ones_like(start_bins, dtype=bool)
    # the column at start bin 0 holds demonstration 0 only
    assert members[:, 0].tolist() == [True, False, False] and not fallback[0]
    # the paper: one demonstration, one end bin, zero entropy whatever it meant
    assert conditional_entropy(members, same)[0] == 0.0
    assert weighted_entropy(smoothed_weights(members, valid, 0.0), same)[0] == 0.0
    # smoothing 1: (c + 1/3) / (1 + 1) -> 2/3, 1/6, 1/6 on the demonstrations,
    # so the end bins 0 and 1 carry 2/3 and 1/3
    weights = smoothed_weights(members, valid, 1.0)
    np.testing.assert_allclose(weights[:, 0], [2 / 3, 1 / 6, 1 / 6])
    expected = -(2 / 3 * np.log(2 / 3) + 1 / 3 * np.log(1 / 3))  # 0.6365
    assert weighted_entropy(weights, same)[0] == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.6365141682948128)


def test_smoothing_keeps_zero_entropy_where_every_end_is_the_same_bin():
    start_bins = np.array([[0.0], [1.0], [2.0]])
    end_bins = np.array([[4.0], [4.0], [4.0]])
    members, _ = conditional_column(start_bins, end_bins, np.array([0.0]))
    valid = np.ones_like(start_bins, dtype=bool)
    for a in (0.5, 1.0, 10.0):
        weights = smoothed_weights(members, valid, a)
        np.testing.assert_allclose(weights.sum(axis=0), 1.0)
        entropy = weighted_entropy(weights, end_bin_labels(end_bins))
        assert entropy[0] == pytest.approx(0.0, abs=1e-12)


def test_smoothing_in_the_method_on_simulated_demonstrations():
    """Features whose column holds one demonstration: 0 in the paper, > 0 smoothed unless
    every demonstration ends in one bin (then still ~0)."""
    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    paper = WhatToImitate().fit(pool)
    smoothed = WhatToImitate(smoothing=1.0).fit(pool)
    singles = constants = 0
    for t in range(5):
        scene = scenario.test_case(np.random.default_rng([3, t])).scene
        h_paper = paper.score(scene).entropy
        h_smooth = smoothed.score(scene).entropy
        query = paper.fitted_.features.quantisation.bins(
            paper.score(scene).query, paper.fitted_.features.kinds
        )
        members, fallback = conditional_column(
            paper.fitted_.features.start_bins, paper.fitted_.features.end_bins, query
        )
        single = (members.sum(axis=0) == 1) & ~fallback
        constant = (paper.fitted_.features.end_bins == paper.fitted_.features.end_bins[0]).all(
            axis=0
        )
        assert np.all(h_paper[single] == 0.0)
        assert np.all(h_smooth[single & ~constant] > 0.1)
        np.testing.assert_allclose(h_smooth[constant], 0.0, atol=1e-12)
        singles += int((single & ~constant).sum())
        constants += int(constant.sum())
    assert singles >= 5 and constants >= 1  # both kinds of feature were seen


# ------------------------------------------------------------------- bin_scale


def scaled_demonstrations(demos: DemonstrationSet, k: float) -> DemonstrationSet:
    out = []
    for demo in demos.demonstrations:
        poses = {}
        for name, track in demo.poses.items():
            track = track.copy()
            track[:, :3] *= k
            poses[name] = track
        out.append(Demonstration(demo.name, demo.times.copy(), poses))
    return DemonstrationSet(demos.action, demos.frame, dict(demos.entities), out, demos.source)


def scaled_scene(scene: Scene, k: float) -> Scene:
    poses = {}
    for name, pose in scene.poses.items():
        pose = pose.copy()
        pose[:3] *= k
        poses[name] = pose
    return Scene(scene.frame, poses, dict(scene.entities), scene.source, scene.where)


#: The held-object test's tolerances are metres whatever the bins are: in millimetres
#: they must be given in millimetres too (not part of what ``bin_scale`` claims).
HELD_MM = HeldDetection(tolerance_length=30.0, tolerance_angle=15.0, min_travel=50.0)


@pytest.mark.parametrize("name", ["place_on_coaster", "set_table"])
def test_bin_scale_makes_metres_and_millimetres_the_same_decision(name):
    scenario = get_scenario(name)
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    pool_mm = scaled_demonstrations(pool, 1000.0)
    robust = make_method("robust").fit(pool)
    robust_mm = make_method("robust", held_detection=HELD_MM).fit(pool_mm)
    assert robust_mm.fitted_.features.bin_length == pytest.approx(
        1000.0 * robust.fitted_.features.bin_length, rel=1e-9
    )
    assert robust_mm.fitted_.features.names == robust.fitted_.features.names
    paper = make_method("paper").fit(pool)
    paper_mm = make_method("paper", held_detection=HELD_MM).fit(pool_mm)
    paper_changes = 0
    for t in range(10):
        scene = scenario.test_case(np.random.default_rng([3, t])).scene
        scene_mm = scaled_scene(scene, 1000.0)
        a, b = robust.reproduce(scene), robust_mm.reproduce(scene_mm)
        assert (b.template, b.binding, b.demonstration) == (a.template, a.binding, a.demonstration)
        assert set(b.goal) == set(a.goal)
        for entity in a.goal:
            np.testing.assert_allclose(b.goal[entity][:3], 1000.0 * a.goal[entity][:3], rtol=1e-9)
            assert rotation_angle(b.goal[entity][3:], a.goal[entity][3:]).max() < 1e-9
        np.testing.assert_allclose(
            robust_mm.score(scene_mm).entropy, robust.score(scene).entropy, atol=1e-9
        )
        # the paper's fixed 2 cm bins are 0.02 mm bins now: every start its own bin
        h = dict(zip(paper.fitted_.features.names, paper.score(scene).entropy, strict=True))
        h_mm = dict(
            zip(paper_mm.fitted_.features.names, paper_mm.score(scene_mm).entropy, strict=True)
        )
        common = sorted(set(h) & set(h_mm))
        assert common
        difference = max(abs(h[f] - h_mm[f]) for f in common)
        p, q = paper.reproduce(scene), paper_mm.reproduce(scene_mm)
        paper_changes += difference > 0.5 or (p.template, p.demonstration) != (
            q.template,
            q.demonstration,
        )
    assert paper_changes >= 8  # observed: 10 of 10


# -------------------------------------------------------------- context_weight


def test_context_chooses_a_demonstration_with_the_fork_on_the_test_side():
    """set_table: the fork is always left at test time; with context the nearest
    demonstration has it left too, without context about as often as not."""
    scenario = get_scenario("set_table")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    left = {d.name: fork_left(d) for d in pool.demonstrations}
    assert sum(left.values()) == 6  # the pool alternates the sides
    cases = [scenario.test_case(np.random.default_rng([7, t])) for t in range(40)]
    assert all(relative_pose(c.scene.poses["fork"], c.scene.poses["plate"])[1] > 0 for c in cases)
    with_context = make_method("robust").fit(pool)
    without = make_method("robust", context_weight=0.0).fit(pool)
    assert with_context.context_weight == 1.0 and without.context_weight == 0.0
    share = {}
    for label, model in (("with", with_context), ("without", without)):
        chosen = [model.reproduce(c.scene).demonstration for c in cases]
        share[label] = np.mean([left[name] for name in chosen])
    assert share["with"] >= 0.95  # observed: 40 / 40
    assert share["without"] <= 0.75  # observed: 16 / 40
    assert share["with"] - share["without"] >= 0.3


def test_context_distances_are_the_whole_context_tables_columns():
    """A decision computes the context of the candidate it reproduces only (its own
    table of ``context_columns_[c]``): the same numbers as the whole context table's."""
    from imitrec.method.features import FeatureTable

    scenario = get_scenario("set_table")
    model = make_method("robust").fit(scenario.demonstration_pool(np.random.default_rng(0)))
    scenes = [scenario.test_case(np.random.default_rng([7, t])).scene for t in range(6)]
    batch, _ = model.score_many(scenes)
    whole = FeatureTable(
        model.fitted_.nearest.context.table.features, model.fitted_.prepared.entity_names, {}
    )
    context = whole.values_from_matrices(batch.matrices)
    checked = 0
    for c in range(len(model.fitted_.theta)):
        if model.fitted_.decision_arrays(c).context is None:  # no other object
            assert not len(model.fitted_.nearest.context.columns[c])
            continue
        table, start, _, _ = model.fitted_.decision_arrays(c).context
        checked += 1
        ctx = model.fitted_.nearest.context.columns[c]
        np.testing.assert_array_equal(table.values_from_matrices(batch.matrices), context[:, ctx])
        np.testing.assert_array_equal(start, model.fitted_.nearest.context.start[:, ctx])
    assert checked


# ------------------------------------------------------------------ neighbours


def test_neighbours_never_average_the_two_sides_of_the_plate():
    """set_table_no_fork without context: the three nearest demonstrations often put the
    cup on both sides, but the goal combines only demonstrations of the nearest one's
    side (every one of them, robust's default)."""
    scenario = get_scenario("set_table_no_fork")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    left = np.array([fork_left(d) for d in pool.demonstrations])
    model = make_method("robust", context_weight=0.0).fit(pool)
    single = make_method("robust", context_weight=0.0, neighbours=1).fit(pool)
    assert model.neighbours is None  # every agreeing demonstration
    mixed = averaged = 0
    for t in range(40):
        scene = scenario.test_case(np.random.default_rng([8, t])).scene
        assert "fork" not in scene.poses
        decision = model.reproduce(scene)
        y = relative_pose(decision.goal["cup"], scene.poses["plate"])[1]
        assert abs(y) > 0.1, f"case {t}: the cup between the two sides (y = {y:.3f})"
        scored = model.score(scene)
        _, distances = model.nearest(int(scored.ranking[0]), scored)
        nearest3 = np.argsort(distances, kind="stable")[:3]
        mixed += len(set(left[nearest3])) > 1
        sides = {bool(left[model.fitted_.nearest.names.index(n)]) for n in decision.goal_sources}
        assert sides == {bool(left[model.fitted_.nearest.names.index(decision.demonstration)])}
        alone = single.reproduce(scene).goal["cup"]
        averaged += np.linalg.norm(decision.goal["cup"][:3] - alone[:3]) > 1e-6
    assert mixed >= 10  # observed: 22 of 40 -- a plain mean would land between
    assert averaged >= 30  # the option is at work


def test_neighbours_none_combines_every_agreeing_demonstration_and_k_caps_them():
    rng = np.random.default_rng(6)
    demos = place_on_coaster(rng, n=8, noise=0.002)
    scene = place_scene(rng)
    every = make_method("robust").fit(demos).reproduce(scene)
    assert sorted(every.goal_sources) == sorted(d.name for d in demos.demonstrations)
    three = make_method("robust", neighbours=3).fit(demos).reproduce(scene)
    assert three.goal_sources == every.goal_sources[:3]
    one = make_method("robust", neighbours=1).fit(demos).reproduce(scene)
    assert one.goal_sources == [one.demonstration] and one.goal_penalty is None


@pytest.mark.slow
def test_neighbours_agreeing_goals_average_the_noise_out():
    """Noisy markers (4 mm): the mean of three agreeing neighbours' goals is nearer the
    true cup pose than the nearest demonstration's alone, on average."""
    errors = {1: [], 3: []}
    for s in range(40):
        rng = np.random.default_rng([5, s])
        demos = place_on_coaster(rng, n=8, noise=0.004)
        scene = place_scene(rng)
        truth = compose(scene.poses["coaster"], CUP_ON_COASTER)
        templates = set()
        for k in errors:
            decision = WhatToImitate(neighbours=k).fit(demos).reproduce(scene)
            templates.add(decision.template)
            errors[k].append(np.linalg.norm(decision.goal["cup"][:3] - truth[:3]))
        assert len(templates) == 1  # the option changes the goal, not the choice
    one, three = np.array(errors[1]), np.array(errors[3])
    assert three.mean() < 0.9 * one.mean()  # observed: 13.5 mm against 17.6 mm
    assert (three < one).mean() >= 0.6  # observed: 35 of 40


# ------------------------------------------------------------------- regression


def overshooting_end(start: np.ndarray, red: np.ndarray, k: float = 0.03) -> np.ndarray:
    """12 cm above the red cup, overshot by ``k`` times the reach (in the cup's frame)."""
    rel = relative_pose(start[None], red[None])[0]
    return compose(red, pose_from_xyz_yaw([-k * rel[0], -k * rel[1], 0.12]))


def overshooting_reaches(rng: np.random.Generator, n: int = 8, samples: int = 8):
    demos = []
    for d in range(n):
        red, start = random_table_pose(rng), random_gripper_start(rng)
        still = np.ones((samples, 1))
        poses = {
            "gripper": straight_track(start, overshooting_end(start, red), samples),
            "red": still * red,
            "green": still * GREEN,
            "blue": still * BLUE,
        }
        demos.append(Demonstration(f"reach-{d + 1:02d}", np.linspace(0.0, 2.0, samples), poses))
    return DemonstrationSet("reach_for_red_cup", "torso", reaching_entities(), demos)


@pytest.mark.slow
def test_regression_follows_an_end_that_depends_on_the_start():
    """The teacher overshoots the cup by 3 % of the reach: the mean of the agreeing goals
    misses by that much, the regression on the start features follows it."""
    errors = {False: [], True: []}
    for s in range(30):
        rng = np.random.default_rng([11, s])
        demos = overshooting_reaches(rng)
        scene = reaching_scene(rng)
        truth = overshooting_end(scene.poses["gripper"], scene.poses["red"])
        for on in errors:
            decision = make_method("robust", regression=on).fit(demos).reproduce(scene)
            assert (decision.template, decision.binding["X"]) == ("gripper_relative_to_X", "red")
            errors[on].append(np.linalg.norm(decision.goal["gripper"][:3] - truth[:3]))
            assert decision.goal_sources[0] == decision.demonstration
            assert len(decision.goal_sources) >= 3
            assert (decision.goal_penalty is not None) == on
    mean, regressed = np.array(errors[False]), np.array(errors[True])
    assert regressed.mean() < 0.3 * mean.mean()  # observed: 1.2 mm against 8.6 mm
    assert (regressed < mean).mean() >= 0.8  # observed: 29 of 30


# --------------------------------------------------------------------- denoise


SAMPLES = 20


def denoise_demonstrations(seed: int = 0):
    """Three demonstrations: the gripper carries a cup (held), a plate lies still, a box
    is pushed 15 cm along x while the gripper moves along y.  Marker noise of 3 mm and
    2 deg on every object sample.  Returns the observed set and the true tracks."""
    rng = np.random.default_rng(seed)
    entities = {
        "gripper": Entity("gripper", "end_effector"),
        "cup": Entity("cup", "object"),
        "plate": Entity("plate", "object"),
        "box": Entity("box", "object"),
    }
    s = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    demos, truths = [], []
    for d in range(3):
        gripper = pose_from_xyz_yaw(
            [0.45, -0.1 + 0.02 * d, 0.0] + s * [0.1, 0.25, -0.1], 0.2 * d + 0.4 * s[:, 0]
        )
        grasp = pose_from_xyz_yaw([0.0, 0.004 * d, -0.07], 0.05 * d)
        plate = pose_from_xyz_yaw([0.6, 0.3, -0.25], 0.3 + d)
        box = pose_from_xyz_yaw([0.7, -0.2, -0.22] + s * [0.15, 0.0, 0.0], -0.5)
        true = {
            "gripper": gripper,
            "cup": compose(gripper, grasp[None]),
            "plate": np.repeat(plate[None], SAMPLES, axis=0),
            "box": box,
        }
        observed = {"gripper": gripper.copy()}
        for name in ("cup", "plate", "box"):
            track = true[name].copy()
            track[:, :3] += rng.normal(0.0, 0.003, (SAMPLES, 3))
            noise = Rotation.from_rotvec(rng.normal(0.0, np.radians(2.0), (SAMPLES, 3)))
            track[:, 3:] = (Rotation.from_quat(track[:, 3:]) * noise).as_quat()
            observed[name] = track
        demos.append(Demonstration(f"demo-{d + 1}", np.linspace(0.0, 2.0, SAMPLES), observed))
        truths.append(true)
    return DemonstrationSet("denoise", "torso", entities, demos), truths


def test_denoise_averages_static_objects_and_reattaches_held_ones():
    demos, truths = denoise_demonstrations()
    held = HeldDetection().detect(demos)
    assert held == {"gripper": "cup"}
    clean = denoise(demos, held, HeldDetection())
    for raw, out, true in zip(demos.demonstrations, clean.demonstrations, truths, strict=True):
        # static: constant, equal to the mean (positions; chordal mean of the rotations)
        plate = out.poses["plate"]
        assert np.ptp(plate, axis=0).max() == 0.0
        np.testing.assert_allclose(plate[0, :3], raw.poses["plate"][:, :3].mean(axis=0))
        mean_rotation = Rotation.from_quat(raw.poses["plate"][:, 3:]).mean().as_quat()
        assert rotation_angle(plate[0, 3:], mean_rotation)[0] < 1e-9
        # held: the gripper composed with the mean grasp over the demonstration
        rel = relative_pose(raw.poses["cup"], raw.poses["gripper"])
        grasp = np.concatenate(
            [rel[:, :3].mean(axis=0), Rotation.from_quat(rel[:, 3:]).mean().as_quat()]
        )
        expected = compose(raw.poses["gripper"], grasp[None])
        np.testing.assert_allclose(out.poses["cup"][:, :3], expected[:, :3], atol=1e-12)
        assert rotation_angle(out.poses["cup"][:, 3:], expected[:, 3:]).max() < 1e-9
        # ... and both are nearer the truth than the markers were
        for name in ("plate", "cup"):
            before = np.linalg.norm(raw.poses[name][:, :3] - true[name][:, :3], axis=1)
            after = np.linalg.norm(out.poses[name][:, :3] - true[name][:, :3], axis=1)
            assert after.mean() < 0.5 * before.mean()
        # pushed (moves 15 cm, not with the gripper) and the gripper: untouched
        np.testing.assert_array_equal(out.poses["box"], raw.poses["box"])
        np.testing.assert_array_equal(out.poses["gripper"], raw.poses["gripper"])


def test_denoise_option_of_the_method():
    demos, _ = denoise_demonstrations()
    on = WhatToImitate(denoise=True).fit(demos)
    off = WhatToImitate().fit(demos)
    reference = denoise(demos, on.held_, HeldDetection())
    for a, b, raw in zip(
        on.demonstrations_.demonstrations,
        reference.demonstrations,
        demos.demonstrations,
        strict=True,
    ):
        for name in raw.poses:
            np.testing.assert_array_equal(a.poses[name], b.poses[name])
        assert not np.array_equal(a.poses["plate"], raw.poses["plate"])
    for a, raw in zip(off.demonstrations_.demonstrations, demos.demonstrations, strict=True):
        for name in raw.poses:  # the paper uses the markers as they came
            np.testing.assert_array_equal(a.poses[name], raw.poses[name])


def one_track_at_a_time(demos, held, detection):
    """The denoised tracks, every mean one scipy ``Rotation.mean`` call per track."""
    from imitrec.poses import (
        matrix_from_pose,
        pose_from_matrix,
        pose_is_missing,
        weighted_mean_matrix,
    )

    def mean(rows):
        matrices = matrix_from_pose(rows)[:, None]  # (N, 1, 4, 4): scipy's mean over axis 0
        return pose_from_matrix(weighted_mean_matrix(matrices, np.ones(len(rows))))[0]

    holders = {obj: gripper for gripper, obj in held.items() if obj is not None}
    out = []
    for demo in demos.demonstrations:
        poses = dict(demo.poses)
        for name, track in demo.poses.items():
            seen = ~pose_is_missing(track)
            if demos.entities[name].kind != "object" or seen.sum() < 2:
                continue
            fixed = track.copy()
            if name in holders:
                hand = demo.poses[holders[name]]
                both = seen & ~pose_is_missing(hand)
                if both.sum() >= 2:
                    fixed[both] = compose(hand[both], mean(relative_pose(track[both], hand[both])))
                    poses[name] = fixed
                continue
            positions = track[seen, :3]
            rms = np.sqrt(((positions - positions.mean(axis=0)) ** 2).sum(axis=1).mean())
            if (
                rms < detection.tolerance_length
                and np.linalg.norm(positions[-1] - positions[0]) < detection.min_travel
            ):
                fixed[seen] = mean(track[seen])
                poses[name] = fixed
        out.append(poses)
    return out


def test_denoise_in_batches_is_one_track_at_a_time():
    """Tracks of every length (samples missing at random) averaged in batches give the
    tracks averaged one at a time."""
    demos, _ = denoise_demonstrations(seed=4)
    rng = np.random.default_rng(5)
    for d, demo in enumerate(demos.demonstrations):
        for name in ("cup", "plate", "box"):
            demo.poses[name][rng.random(SAMPLES) < 0.2 * d] = np.nan
    held = HeldDetection().detect(demos)
    clean = denoise(demos, held, HeldDetection())
    expected = one_track_at_a_time(demos, held, HeldDetection())
    for out, poses in zip(clean.demonstrations, expected, strict=True):
        assert set(out.poses) == set(poses)
        for name, track in poses.items():
            np.testing.assert_allclose(out.poses[name], track, rtol=0, atol=1e-12)


# --------------------------------------------------------- drop_unobserved_yaw


def yaw_features(model: WhatToImitate, frame: str) -> set[str]:
    return {
        f.name(frame)
        for c in model.fitted_.candidates.all
        for f in c.features
        if f.function == "yaw"
    }


def test_drop_unobserved_yaw_removes_the_yaw_of_a_point_only():
    """A tracked point (constant identity orientation) has no yaw; the red cup (turned
    differently in every demonstration) keeps its yaw."""
    demos = reaching(np.random.default_rng(3))
    point = []
    for demo in demos.demonstrations:
        poses = dict(demo.poses)
        poses["gripper"] = poses["gripper"].copy()
        poses["gripper"][:, 3:] = [0.0, 0.0, 0.0, 1.0]
        point.append(Demonstration(demo.name, demo.times, poses))
    point = DemonstrationSet(demos.action, demos.frame, dict(demos.entities), point)
    kept = yaw_features(WhatToImitate().fit(point), point.frame)
    dropped = yaw_features(WhatToImitate(drop_unobserved_yaw=True).fit(point), point.frame)
    assert {"rel_yaw(gripper|red)", "pos_yaw(gripper)", "pos_yaw(red)"} <= kept
    assert not {f for f in dropped if "(gripper" in f}  # the point's yaw: gone
    assert "pos_yaw(red)" in dropped  # the red cup's orientation varies: kept
    # the gripper that does turn keeps its yaw features
    turning = yaw_features(WhatToImitate(drop_unobserved_yaw=True).fit(demos), demos.frame)
    assert {"rel_yaw(gripper|red)", "pos_yaw(gripper)", "pos_yaw(red)"} <= turning


# ---------------------------------------------------------------- grasp_prior


def test_grasp_prior_fuse_is_the_precision_weighted_average():
    mean = pose_from_xyz_yaw([0.0, 0.01, -0.07], 0.2)
    observed = pose_from_xyz_yaw([0.004, -0.002, -0.065], -0.1)
    between = np.array([1e-6, 4e-6, 9e-6, 1e-3])
    noise = np.array([4e-6, 4e-6, 1e-6, 3e-3])
    fused = GraspPrior(mean, between, noise).fuse(observed)
    # per axis: (g_obs / noise + g_prior / between) / (1 / noise + 1 / between)
    x = (0.004 / 4e-6 + 0.0 / 1e-6) / (1 / 4e-6 + 1 / 1e-6)  # 0.0008
    y = (-0.002 / 4e-6 + 0.01 / 4e-6) / (2 / 4e-6)  # 0.004
    z = (-0.065 / 1e-6 + -0.07 / 9e-6) / (1 / 1e-6 + 1 / 9e-6)  # -0.0655
    np.testing.assert_allclose(fused[:3], [x, y, z], rtol=1e-12)
    np.testing.assert_allclose(fused[:3], [0.0008, 0.004, -0.0655], rtol=1e-12)
    # two rotations about z: the weighted chordal mean is the weighted circular mean
    w_obs, w_prior = 1 / 3e-3, 1 / 1e-3
    yaw = np.arctan2(
        w_obs * np.sin(-0.1) + w_prior * np.sin(0.2), w_obs * np.cos(-0.1) + w_prior * np.cos(0.2)
    )
    assert rotation_angle(fused[3:], pose_from_xyz_yaw([0, 0, 0], yaw)[3:])[0] < 1e-9
    assert 0.12 < yaw < 0.13  # three quarters of the way to the prior


@pytest.mark.parametrize(
    ("noise", "towards"), [(1.0, "prior"), (1e-14, "observation")], ids=["noisy", "precise"]
)
def test_grasp_prior_fuse_follows_the_more_precise(noise, towards):
    mean = pose_from_xyz_yaw([0.0, 0.0, -0.07], 0.1)
    observed = pose_from_xyz_yaw([0.01, -0.01, -0.06], -0.2)
    prior = GraspPrior(mean, np.full(4, 1e-5), np.full(4, noise))
    fused = prior.fuse(observed)
    target = mean if towards == "prior" else observed
    other = observed if towards == "prior" else mean
    assert np.linalg.norm(fused[:3] - target[:3]) < 1e-4
    assert rotation_angle(fused[3:], target[3:])[0] < 1e-4
    assert np.linalg.norm(fused[:3] - other[:3]) > 0.01


def test_grasp_prior_statistics_of_constructed_grasps():
    """Three demonstrations, exact grasps offset by -3, 0, +3 mm in z: between-variance
    6e-6 m^2 in z, no sample-to-sample noise."""
    demos = []
    s = np.linspace(0.0, 1.0, 10)[:, None]
    for d, dz in enumerate((-0.003, 0.0, 0.003)):
        gripper = pose_from_xyz_yaw([0.4, 0.0, 0.0] + s * [0.2, 0.1, -0.1], 0.3 * s[:, 0])
        cup = compose(gripper, compose(GRASP, pose_from_xyz_yaw([0.0, 0.0, dz]))[None])
        demos.append(
            Demonstration(f"d{d}", np.linspace(0, 1, 10), {"gripper": gripper, "cup": cup})
        )
    entities = {"gripper": Entity("gripper", "end_effector"), "cup": Entity("cup", "object")}
    prior = grasp_prior(DemonstrationSet("carry", "torso", entities, demos), "gripper", "cup")
    np.testing.assert_allclose(prior.mean[:3], [0.0, 0.0, -0.07], atol=1e-12)
    np.testing.assert_allclose(prior.between[:3], [0.0, 0.0, 6e-6], atol=1e-15)
    np.testing.assert_allclose(prior.noise, 0.0, atol=1e-15)
    # no scatter within a demonstration: one observation is exact and wins
    observed = compose(GRASP, pose_from_xyz_yaw([0.0, 0.0, 0.002]))
    np.testing.assert_allclose(prior.fuse(observed)[:3], observed[:3], atol=1e-9)


# ---------------------------------------------------------------- fair support


def test_fair_support_takes_the_saucer_not_the_plate_seen_in_two_demonstrations():
    """The bias of issue 12, built: five demonstrations of the mug on the saucer, a plate
    lying at random in two of them.  Relations to the plate rest on two demonstrations,
    so their entropies are at most ln 2: without the fix robust takes the plate as the
    reference in every scene that has one; with it, the saucer in every one (both
    without contact_ties, which would take the saucer, nearer the mug's end, in 3 of the
    12 where the two tie at 5 demonstrations' resolution)."""
    scenario = get_scenario("mug_on_saucer")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    seen = [i for i, d in enumerate(pool.demonstrations) if np.isfinite(d.poses["plate"]).any()]
    unseen = [i for i in range(len(pool.demonstrations)) if i not in seen]
    demos = subset(pool, seen[:2] + unseen[:3])
    cases = [scenario.test_case(np.random.default_rng([5, t])) for t in range(40)]
    cases = [case for case in cases if "plate" in case.scene.poses][:12]
    assert len(cases) == 12
    for fair, plate_picks, successes in ((False, 12, 0), (True, 0, 12)):
        method = RobustWhatToImitate(fair_support=fair, contact_ties=False).fit(demos)
        decisions = [method.reproduce(case.scene) for case in cases]
        assert sum(d.binding.get("X") == "plate" for d in decisions) == plate_picks, fair
        assert (
            sum(scenario.success(c, d.goal) for c, d in zip(cases, decisions, strict=True))
            == successes
        )


def test_fair_support_changes_nothing_where_every_demonstration_sees_every_feature():
    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    a = RobustWhatToImitate(fair_support=False).fit(pool)
    b = RobustWhatToImitate(fair_support=True).fit(pool)
    for t in range(5):
        scene = scenario.test_case(np.random.default_rng([3, t])).scene
        np.testing.assert_array_equal(a.score(scene).entropy, b.score(scene).entropy)


# -------------------------------------------------------------------- presets


def test_robust_preset_switches_every_option_on():
    robust = make_method("robust")
    assert isinstance(robust, RobustWhatToImitate) and robust.name == "robust"
    for option, (_, on) in OPTIONS.items():
        assert getattr(robust, option) == on, option
    # each option can still be switched off on its own
    assert make_method("robust", context_weight=0.0).context_weight == 0.0


def test_paper_preset_is_faithful():
    paper = make_method("paper")
    assert type(paper) is WhatToImitate and paper.name == "paper"
    for option, (off, _) in OPTIONS.items():
        assert getattr(paper, option) == off, option
    # robust with every option off decides exactly as the paper
    scenario = get_scenario("set_table")
    pool = scenario.demonstration_pool(np.random.default_rng(0))
    offs = {option: off for option, (off, _) in OPTIONS.items()}
    plain = RobustWhatToImitate(**offs).fit(pool)
    paper.fit(pool)
    for t in range(5):
        scene = scenario.test_case(np.random.default_rng([9, t])).scene
        a, b = paper.reproduce(scene), plain.reproduce(scene)
        assert (a.template, a.binding, a.demonstration, a.score) == (
            b.template,
            b.binding,
            b.demonstration,
            b.score,
        )
        for entity in a.goal:
            np.testing.assert_array_equal(a.goal[entity], b.goal[entity])


@pytest.mark.parametrize("name", fast_first(PAPER_SCENARIOS, "reach_red_cup"))
def test_robust_is_never_below_the_paper(name):
    paper = evaluate(name, "paper", [5], trials=40, seed=0).results[0]
    robust = evaluate(name, "robust", [5], trials=40, seed=0).results[0]
    assert robust.trials == paper.trials == 40
    assert robust.success_rate >= paper.success_rate


# --------------------------------------------------------- trajectory_smoothing
def test_trajectory_smoothing_changes_the_path_only():
    from imitrec.methods import make_method
    from imitrec.sim import get_scenario

    scenario = get_scenario("place_on_coaster")
    pool = scenario.demonstration_pool(np.random.default_rng([0, 0]))
    smooth = make_method("robust").fit(pool)
    rough = make_method("robust", trajectory_smoothing=0.0).fit(pool)
    paper = make_method("paper").fit(pool)
    assert smooth.trajectory_smoothing > 0 and paper.trajectory_smoothing == 0
    reversals = {"smooth": 0, "rough": 0}
    for t in range(8):
        case = scenario.test_case(np.random.default_rng([0, 1, t]))
        a, b = smooth.reproduce(case.scene), rough.reproduce(case.scene)
        assert (a.template, a.binding, a.demonstration) == (b.template, b.binding, b.demonstration)
        for name in a.goal:
            np.testing.assert_array_equal(a.goal[name], b.goal[name])
        ta, tb = a.trajectory["gripper"], b.trajectory["gripper"]
        np.testing.assert_array_equal(ta[[0, -1]], tb[[0, -1]])
        assert np.abs(ta[:, :3] - tb[:, :3]).max() < 0.01  # the same path, less jitter
        for key, track, times in (("smooth", ta, a.times), ("rough", tb, b.times)):
            last = np.diff(track[times >= times[-1] - 0.5, :3], axis=0)
            reversals[key] += int((np.diff(np.sign(last), axis=0) != 0).sum())
    assert reversals["smooth"] < 0.3 * reversals["rough"]


def test_goals_a_symmetry_apart_are_not_averaged_into_neither():
    """A fork taken along its handle from either end: reach goals half a turn apart."""
    from factories import GREEN, REACH, random_gripper_start, random_table_pose, straight_track

    from imitrec.poses import compose, pose_from_xyz_yaw, relative_pose, wrap_angle, yaw_of
    from imitrec.scene import Demonstration, Entity

    rng = np.random.default_rng(7)
    entities = {
        "gripper": Entity("gripper", "end_effector"),
        "fork": Entity("fork", "object", {"category": "fork"}),
        "green": Entity("green", "object", {"category": "cup"}),
    }
    demos = []
    for d in range(8):
        fork = random_table_pose(rng)
        turn = compose(REACH, pose_from_xyz_yaw([0.0, 0.0, 0.0], np.pi * (d % 2)))
        gripper = straight_track(random_gripper_start(rng), compose(fork, turn), 8)
        still = np.ones((8, 1))
        poses = {"gripper": gripper, "fork": still * fork, "green": still * GREEN}
        demos.append(Demonstration(f"d{d}", np.linspace(0.0, 2.0, 8), poses))
    demos = DemonstrationSet("reach_fork", "torso", entities, demos)
    method = RobustWhatToImitate().fit(demos)
    for _ in range(10):
        scene = Scene(
            "torso",
            {"gripper": random_gripper_start(rng), "fork": random_table_pose(rng), "green": GREEN},
        )
        decision = method.reproduce(scene)
        assert decision.binding.get("X") == "fork"
        relative = relative_pose(decision.goal["gripper"], scene.poses["fork"])
        turned = abs(wrap_angle(yaw_of(relative[3:]) - yaw_of(REACH[3:])))
        assert min(turned, np.pi - turned) < np.deg2rad(5), np.rad2deg(turned)


@pytest.mark.parametrize("tilt_reward", [False, True])
def test_without_tilt_reward_the_added_tilts_are_judged_but_not_rewarded(tilt_reward):
    """Eq. (10)'s L counts a candidate's own features with ``tilt_reward=False``: the roll
    and pitch ``tilt`` adds see the orientation (their entropy counts) but, constant for
    everything upright in every frame, would reward templates for their size alone."""
    import math
    from pathlib import Path

    from imitrec.files import load_demonstrations, load_scene
    from imitrec.methods import make_method

    examples = Path(__file__).parents[1] / "examples"
    demos = load_demonstrations(examples / "place_cup_on_coaster.json")
    model = make_method("robust", tilt_reward=tilt_reward).fit(demos)
    candidates = model.reproduce(load_scene(examples / "scene.json")).candidates
    tilted = 0
    for c in candidates:
        tilts = sum(f.name.startswith(("rel_roll", "rel_pitch", "pos_roll", "pos_pitch"))
                    for f in c.features)  # fmt: skip
        tilted += tilts
        rewarded = c.dimensions if tilt_reward else c.dimensions - tilts
        expected = -2 * c.log_likelihood - 0.5 * rewarded * math.log(len(demos.demonstrations))
        assert c.score == pytest.approx(expected, abs=1e-9)
    assert tilted > 0


@pytest.mark.slow
def test_pbdlib_drawings_in_eights_keep_the_target_frame_alone_without_tilt_reward():
    """pbdlib-python's tp_hmm_reg uses 8 drawings: on every 8 of reach_target's 9, each
    left out in turn (72 decisions), robust takes the target frame alone; with
    ``tilt_reward=False`` ahead of any fusion with the start frame by more than 1 in beta
    (measured 2.26, as before ``tilt`` came in), with the added tilts rewarded (robust's
    default) by less (measured 0.31: one drawing from being fused)."""
    from pathlib import Path

    from imitrec.evaluation.leave_one_out import start_scene
    from imitrec.evaluation.trials import subset
    from imitrec.methods import make_method
    from imitrec.recordings import import_pbdlib

    path = Path(__file__).parents[1] / "examples" / "pbdlib" / "reach_target.npy"
    demos = import_pbdlib(path)
    margins = {True: [], False: []}
    for drop in range(9):
        eight = subset(demos, [i for i in range(9) if i != drop])
        for k in range(8):
            rest = subset(eight, [i for i in range(8) if i != k])
            for rewarded, found in margins.items():
                model = make_method("robust", tilt_reward=rewarded).fit(rest)
                decision = model.reproduce(start_scene(eight, k))
                chosen = (decision.template, decision.binding["X"])
                assert chosen == ("gripper_relative_to_X", "frame_1")
                fused = min(c.score for c in decision.candidates if "_and_Y" in c.template)
                found.append(fused - decision.candidates[0].score)
    assert min(margins[False]) > 1.0 > min(margins[True]), (min(margins[False]), min(margins[True]))


def test_without_uninformative_reward_features_under_a_bin_in_every_frame_earn_nothing():
    """``uninformative_reward=False``: the roll and pitch of the upright cup and gripper
    stay within a bin in every frame of the shipped example, so they count in the
    likelihood but not in Eq. (10)'s L (nor as regressors of the goal); the rest still
    earn ``alpha ln|D|`` each, and nothing that varies somewhere is dropped."""
    import math
    from pathlib import Path

    from imitrec.files import load_demonstrations, load_scene
    from imitrec.methods import make_method

    examples = Path(__file__).parents[1] / "examples"
    demos = load_demonstrations(examples / "place_cup_on_coaster.json")
    model = make_method("robust", uninformative_reward=False).fit(demos)
    fitted = model.fitted_.features
    ignored = {f for f, u in zip(fitted.features, fitted.uninformative, strict=True) if u}
    assert {(f.function, f.entity) for f in ignored} == {
        (t, e) for t in ("roll", "pitch") for e in ("cup", "gripper")
    }
    names = {f.name(demos.frame) for f in ignored}
    candidates = model.reproduce(load_scene(examples / "scene.json")).candidates
    for c in candidates:
        rewarded = c.dimensions - sum(f.name in names for f in c.features)
        expected = -2 * c.log_likelihood - 0.5 * rewarded * math.log(len(demos.demonstrations))
        assert c.score == pytest.approx(expected, abs=1e-9)
    assert make_method("robust").fit(demos).fitted_.features.uninformative is None
