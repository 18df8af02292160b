"""``imitrec import-bag``: synthetic recordings in all three formats, against the truth."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).parent))

import bagfactory as bf  # noqa: E402
from marks import fast_first  # noqa: E402

from imitrec.cli import main  # noqa: E402
from imitrec.errors import InputError  # noqa: E402
from imitrec.files import load_demonstrations  # noqa: E402
from imitrec.poses import compose, pose_from_xyz_yaw  # noqa: E402
from imitrec.recordings import BagOptions, import_bags, load_map, load_ranges  # noqa: E402
from imitrec.recordings.mapping import map_from_dict  # noqa: E402

pytest.importorskip("rosbags")

FORMATS = ["ros1", "sqlite3", "mcap"]
START = pose_from_xyz_yaw([0.5, -0.3, 0.0], 0.2)
GOAL = pose_from_xyz_yaw([0.6, 0.1, -0.1], -0.5)
MM, DEG = 1e-3, 0.1


def bag_path(directory: Path, name: str, fmt: str) -> Path:
    return directory / (f"{name}.bag" if fmt == "ros1" else name)


def record(directory: Path, name: str, fmt: str, scenario: bf.Scenario) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    return bf.write_bag(bag_path(directory, name, fmt), fmt, scenario)


def write_map(directory: Path, data=None, name="map.yaml") -> Path:
    path = directory / name
    path.write_text(yaml.safe_dump(bf.MAP if data is None else data))
    return path


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def errors_of(demo, scenario: bf.Scenario, entity: str, start: float):
    """Largest position (m) and angle (deg) error of ``entity`` against the truth."""
    got = demo.poses[entity]
    seen = ~np.isnan(got).any(axis=1)
    truth = scenario.truth(entity, demo.times[seen] + start)
    position = np.linalg.norm(got[seen, :3] - truth[:, :3], axis=1).max()
    rotation = Rotation.from_quat(got[seen, 3:]).inv() * Rotation.from_quat(truth[:, 3:])
    return position, np.degrees(rotation.magnitude().max())


@pytest.fixture(scope="module")
def scenario():
    return bf.Scenario(gripper=bf.reach(START, GOAL))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, scenario):
    """The same two recordings as ROS 1, sqlite3 and mcap bags; and their map."""
    root = tmp_path_factory.mktemp("bags")
    other = bf.Scenario(
        gripper=bf.reach(GOAL, START), mug=pose_from_xyz_yaw([0.7, 0.0, -0.22], -1.0)
    )
    bags = {}
    for fmt in FORMATS:
        bags[fmt] = [
            record(root / fmt, "rec1", fmt, scenario),
            record(root / fmt, "rec2", fmt, other),
        ]
    return root, write_map(root), bags


@pytest.mark.slow
def test_every_format_matches_the_truth(recorded, scenario, capsys):
    root, map_file, bags = recorded
    for fmt in FORMATS:
        out = root / f"{fmt}.json"
        code, _, err = run(capsys, "import-bag", *bags[fmt], "--map", map_file, "-o", out)
        assert code == 0, err
        demos = load_demonstrations(out)
        assert demos.frame == bf.FRAME
        assert demos.action == "place_mug_on_saucer"
        assert list(demos.entities) == ["hand", "mug", "saucer"]
        assert demos.entities["mug"].properties == {"category": "mug"}
        assert demos.entities["hand"].kind == "end_effector"
        demo = demos.demonstrations[0]
        assert demo.name == "rec1"
        # every entity is first known when the saucer's first PoseStamped is stamped
        # (0.303 s), last known at its last one (5.903 s); 10 Hz in between
        assert np.allclose(np.diff(demo.times), 0.1)
        assert demo.times[-1] == pytest.approx(5.6)
        for entity in ("hand", "mug", "saucer"):
            position, angle = errors_of(demo, scenario, entity, 0.303)
            assert position <= MM, (fmt, entity, position)
            assert angle <= DEG, (fmt, entity, angle)
        assert "warning" not in err


def test_ros1_and_ros2_siblings_give_the_same_demonstrations(recorded, capsys):
    root, map_file, bags = recorded
    loaded = {}
    for fmt in FORMATS:
        out = root / f"same-{fmt}.json"
        assert run(capsys, "import-bag", *bags[fmt], "-m", map_file, "-o", out)[0] == 0
        loaded[fmt] = load_demonstrations(out)
    reference = loaded["ros1"]
    for fmt in ("sqlite3", "mcap"):
        for a, b in zip(reference.demonstrations, loaded[fmt].demonstrations, strict=True):
            assert a.name == b.name
            assert np.allclose(a.times, b.times, atol=1e-12)
            for entity in a.poses:
                assert np.allclose(a.poses[entity], b.poses[entity], atol=1e-12)


def test_ros2_bag_file_paths_and_library_api(recorded):
    """A ROS 2 bag may be given by its .db3/.mcap file; the library API matches the CLI."""
    _, map_file, bags = recorded
    mapping = load_map(map_file)
    by_dir = import_bags(bags["mcap"], mapping)
    by_file = import_bags([next(b.glob("*.mcap")) for b in bags["mcap"]], mapping)
    assert [d.name for d in by_file.demonstrations] == ["rec1", "rec2"]
    for a, b in zip(by_dir.demonstrations, by_file.demonstrations, strict=True):
        assert np.allclose(a.poses["mug"], b.poses["mug"])
    calls = []
    import_bags(bags["ros1"], mapping, progress=lambda s, d, t: calls.append((s, d, t)))
    assert calls and calls[-1][1] == calls[-1][2] > 0


def test_rate_option(recorded, capsys):
    root, map_file, bags = recorded
    out = root / "rate.json"
    assert (
        run(capsys, "import-bag", *bags["ros1"], "-m", map_file, "-o", out, "--rate", "4")[0] == 0
    )
    times = load_demonstrations(out).demonstrations[0].times
    assert np.allclose(np.diff(times)[:-1], 0.25)
    assert times[-1] == pytest.approx(5.6)  # the end is kept exactly


@pytest.mark.slow
def test_old_tf_message_type_and_held_mug(tmp_path, capsys):
    """ROS 1's ``tf/tfMessage``; a mug carried by the gripper, seen by a panning head."""
    scenario = bf.Scenario(gripper=bf.reach(START, GOAL), held=True, tf_type="tf/msg/tfMessage")
    bags = [record(tmp_path, n, "ros1", scenario) for n in ("a", "b")]
    out = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", out)
    assert code == 0, err
    demo = load_demonstrations(out).demonstrations[0]
    for entity in ("hand", "mug", "saucer"):
        position, angle = errors_of(demo, scenario, entity, 0.303)
        assert position <= MM and angle <= DEG, (entity, position, angle)


@pytest.mark.parametrize("which", fast_first([None, "ar_track_alvar_msgs/msg/AlvarMarkers"]))
def test_bags_without_type_definitions(tmp_path, capsys, scenario, which):
    """Older ROS 2 bags carry no definitions: AlvarMarkers is registered from its .msg text."""
    bags = [record(tmp_path, n, "sqlite3", scenario) for n in ("a", "b")]
    for bag in bags:
        bf.drop_definitions(bag, which)
    out = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", out)
    assert code == 0, err
    position, angle = errors_of(load_demonstrations(out).demonstrations[0], scenario, "mug", 0.303)
    assert position <= MM and angle <= DEG


def test_short_gap_is_bridged_with_a_warning(tmp_path, capsys):
    scenario = bf.Scenario(gripper=bf.reach(START, GOAL), marker_gaps=[(2.0, 2.6)])
    bags = [record(tmp_path, n, "mcap", scenario) for n in ("a", "b")]
    out = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", out)
    assert code == 0, err
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 2  # one per bag
    assert "mug (marker 4)" in warnings[0] and "bridged 1 gap" in warnings[0]
    demo = load_demonstrations(out).demonstrations[0]
    assert not np.isnan(demo.poses["mug"]).any()
    position, angle = errors_of(demo, scenario, "mug", 0.303)
    assert position <= MM and angle <= DEG


@pytest.mark.slow
def test_long_gap_is_left_out(tmp_path, capsys):
    scenario = bf.Scenario(gripper=bf.reach(START, GOAL), marker_gaps=[(2.0, 3.5)])
    bags = [record(tmp_path, n, "ros1", scenario) for n in ("a", "b")]
    out = tmp_path / "demos.json"
    code, _, err = run(
        capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", out, "--max-gap", "0.8"
    )
    assert code == 0, err
    assert "more than --max-gap 0.8 s: its poses are left out there" in err
    data = json.loads(out.read_text())
    samples = data["demonstrations"][0]["samples"]
    missing = [s["time"] + 0.303 for s in samples if "mug" not in s["poses"]]
    assert missing and 1.99 < min(missing) and max(missing) < 3.51
    assert "mug" in samples[0]["poses"] and "mug" in samples[-1]["poses"]
    # with a longer --max-gap the same gap is bridged
    code, _, err = run(
        capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", out, "--max-gap", "2"
    )
    assert code == 0 and "bridged" in err
    assert not np.isnan(load_demonstrations(out).demonstrations[0].poses["mug"]).any()


def test_offset_and_marker_topic(tmp_path, capsys, scenario):
    """``offset`` is the entity's pose in the tracked frame; topics are options."""
    bags = [record(tmp_path, n, "ros1", scenario) for n in ("a", "b")]
    offset = pose_from_xyz_yaw([0.0, 0.04, 0.05], 0.5)
    data = copy.deepcopy(bf.MAP)
    data["entities"]["mug"]["offset"] = {
        "position": [0.0, 0.04, 0.05],
        "orientation": [float(v) for v in offset[3:]],
    }
    out = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-bag", *bags, "-m", write_map(tmp_path, data), "-o", out)
    assert code == 0, err
    demo = load_demonstrations(out).demonstrations[0]
    assert np.allclose(demo.poses["mug"], compose(scenario.mug, offset)[None], atol=1e-6)
    code, _, err = run(
        capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", out, "--marker-topic", "/m"
    )
    assert code == 2 and "no topic /m" in err


def test_split_standstill(tmp_path, capsys):
    a = pose_from_xyz_yaw([0.5, -0.3, 0.0], 0.2)
    b = pose_from_xyz_yaw([0.6, 0.1, -0.1], -0.5)
    c = pose_from_xyz_yaw([0.4, 0.2, 0.05], 0.8)
    waypoints = [(1.5, a), (3.5, b), (5.5, b), (7.5, c), (9.5, c), (11.5, a), (13.0, a)]
    scenario = bf.Scenario(gripper=bf.smooth_path(waypoints), duration=13.0)
    bag = record(tmp_path, "session", "sqlite3", scenario)
    out = tmp_path / "demos.json"
    code, _, err = run(
        capsys, "import-bag", bag, "-m", write_map(tmp_path), "-o", out,
        "--split", "standstill", "--standstill-speed", "0.01", "--standstill-duration", "1.0",
    )  # fmt: skip
    assert code == 0, err
    demos = load_demonstrations(out).demonstrations
    assert [d.name for d in demos] == ["session-01", "session-02", "session-03"]
    for demo, (first, last) in zip(demos, [(a, b), (b, c), (c, a)], strict=True):
        hand = demo.poses["hand"]
        assert np.linalg.norm(hand[0, :3] - first[:3]) < 0.005
        assert np.linalg.norm(hand[-1, :3] - last[:3]) < 0.005
        assert 1.9 <= demo.times[-1] <= 2.25  # the 2 s motion, within a sample each side


@pytest.mark.slow
def test_split_ranges(tmp_path, capsys):
    a = pose_from_xyz_yaw([0.5, -0.3, 0.0], 0.2)
    b = pose_from_xyz_yaw([0.6, 0.1, -0.1], -0.5)
    path = bf.smooth_path([(1.0, a), (3.0, b), (5.0, b), (7.0, a), (8.0, a)])
    scenario = bf.Scenario(gripper=path, duration=8.0)
    bag = record(tmp_path, "session", "ros1", scenario)
    ranges = tmp_path / "ranges.yaml"
    ranges.write_text(
        yaml.safe_dump(
            [
                {"name": "there", "start": 0.5, "end": 3.5},
                {"name": "back", "start": 4.5, "end": 7.5},
            ]
        )
    )
    out = tmp_path / "demos.json"
    code, _, err = run(
        capsys, "import-bag", bag, "-m", write_map(tmp_path), "-o", out, "--split", ranges
    )
    assert code == 0, err
    there, back = load_demonstrations(out).demonstrations
    assert (there.name, back.name) == ("there", "back")
    assert there.times[-1] == pytest.approx(3.0) and back.times[-1] == pytest.approx(3.0)
    for demo, start in ((there, 0.5), (back, 4.5)):
        position, angle = errors_of(demo, scenario, "hand", start)
        assert position <= MM and angle <= DEG
    # several bags: ranges without `bag` apply to each, named <bag>-<name>; `bag` picks one
    other = record(tmp_path, "other", "ros1", scenario)
    ranges.write_text(
        yaml.safe_dump(
            {"ranges": [{"name": "there", "start": 0.5, "end": 3.5},
                        {"name": "back", "start": 4.5, "end": 7.5, "bag": "other"}]}
        )
    )  # fmt: skip
    code, _, err = run(
        capsys, "import-bag", bag, other, "-m", write_map(tmp_path), "-o", out, "--split", ranges
    )
    assert code == 0, err
    names = [d.name for d in load_demonstrations(out).demonstrations]
    assert names == ["session-there", "other-there", "back"]
    assert load_ranges(ranges)[1].bag == "other"


# --------------------------------------------------------------------------- bad input


@pytest.fixture(scope="module")
def gapped(tmp_path_factory, scenario) -> Path:
    """A good bag with a gap warned about (recorded once: the bad cases only read it)."""
    gripper = scenario.gripper
    directory = tmp_path_factory.mktemp("gapped")
    return record(directory, "good", "ros1", bf.Scenario(gripper=gripper, marker_gaps=[(2.0, 2.6)]))


def _bad(tmp_path, scenario, what, good):
    """The good bag ``good`` and a bad one; returns (bags, bad bag, map)."""
    data = copy.deepcopy(bf.MAP)
    if what == "no topic":
        bad = record(
            tmp_path,
            "bad",
            "mcap",
            bf.Scenario(
                gripper=scenario.gripper, streams=frozenset({"tf", "tf_static", "markers"})
            ),
        )
    elif what == "marker never seen":
        bad = record(tmp_path, "bad", "sqlite3", scenario)
        data["entities"]["cup"] = {"kind": "object", "marker": 5}
        good = None
    elif what == "no tf path":
        bad = record(
            tmp_path, "bad", "ros1", bf.Scenario(gripper=scenario.gripper, static_chain=False)
        )
    elif what == "no tf at all":
        bad = record(
            tmp_path,
            "bad",
            "ros1",
            bf.Scenario(gripper=scenario.gripper, streams=frozenset({"markers", "saucer"})),
        )
    elif what == "truncated ros1":
        full = record(tmp_path / "full", "bad", "ros1", scenario)
        bad = tmp_path / "bad.bag"
        bad.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    elif what == "truncated mcap":
        bad = record(tmp_path, "bad", "mcap", scenario)
        (file,) = bad.glob("*.mcap")
        file.write_bytes(file.read_bytes()[: file.stat().st_size // 2])
    elif what == "truncated sqlite3":
        bad = record(tmp_path, "bad", "sqlite3", scenario)
        (file,) = bad.glob("*.db3")
        file.write_bytes(file.read_bytes()[:8192])
    elif what == "garbage":
        bad = tmp_path / "bad.bag"
        bad.write_bytes(np.random.default_rng(0).bytes(5000))
    elif what == "missing":
        bad = tmp_path / "bad.bag"
    elif what == "not a bag":
        bad = tmp_path / "bad"
        bad.mkdir()
    return [p for p in (good, bad) if p is not None], bad, write_map(tmp_path, data)


@pytest.mark.parametrize(
    ("what", "message"),
    [
        ("no topic", "entity saucer: no topic /saucer_pose in the bag"),
        (
            "marker never seen",
            "entity cup: marker 5 never seen on /ar_pose_marker (ids seen: 4, 9)",
        ),
        (
            "no tf path",
            "entity mug: no tf path from head_mount_kinect_rgb_optical_frame to torso_lift_link",
        ),
        ("no tf at all", "entity hand: no tf data: the bag has no topic /tf or /tf_static"),
        ("truncated ros1", "cannot read the bag"),
        ("truncated mcap", "cannot read the bag"),
        ("truncated sqlite3", "cannot read the bag"),
        ("garbage", "cannot read the bag"),
        ("missing", "no such file or directory"),
        ("not a bag", "not a ROS 2 bag"),
    ],
)
def test_bad_recordings_exit_2_with_one_line(tmp_path, capsys, scenario, gapped, what, message):
    bags, bad, map_file = _bad(tmp_path, scenario, what, gapped)
    out = tmp_path / "out" / "demos.json"
    out.parent.mkdir()
    code, stdout, err = run(capsys, "import-bag", *bags, "-m", map_file, "-o", out)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"imitrec: {bad}: "), lines[0]
    assert message in lines[0]
    assert "Traceback" not in err and stdout == ""
    assert list(out.parent.iterdir()) == []


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"hand": {"kind": "end_effector"}}, "entities.hand: Value error, no source"),
        ({"hand": {"kind": "end_effector", "tf": "x", "marker": 3}}, "give one source"),
        ({"hand": {"kind": "gripper", "tf": "x"}}, "entities.hand.kind"),
        ({"hand": {"kind": "object", "tf": "x"}}, "entities: no entity of kind end_effector"),
        ({"vase": {"kind": "object", "marker": 4}}, "entities.vase.marker: marker 4 is also 'mug'"),
        ({"mug": {"kind": "object", "marker": "four"}}, "entities.mug.marker"),
        (
            {"mug": {"kind": "object", "marker": 4, "colour": 1}},
            "entities.mug.colour: unknown field",
        ),
    ],
)
def test_bad_map_files(tmp_path, capsys, change, message):
    data = copy.deepcopy(bf.MAP)
    data["entities"].update(change)
    map_file = write_map(tmp_path, data)
    with pytest.raises(InputError) as error:
        load_map(map_file)
    assert str(error.value).startswith(f"{map_file}: ")
    assert message.replace("Value error, ", "") in str(error.value)
    code, _, err = run(
        capsys, "import-bag", tmp_path / "x.bag", "-m", map_file, "-o", tmp_path / "o.json"
    )
    assert code == 2 and len(err.strip().splitlines()) == 1 and str(map_file) in err


def test_map_in_json_and_frame_names(tmp_path):
    data = copy.deepcopy(bf.MAP)
    data["frame"] = "/torso_lift_link"
    path = tmp_path / "map.json"
    path.write_text(json.dumps(data))
    mapping = load_map(path)
    assert mapping.frame == "torso_lift_link"
    assert mapping.entities["mug"].source_kind == "marker"
    with pytest.raises(InputError, match="is the reference frame itself"):
        map_from_dict(
            {**data, "entities": {"hand": {"kind": "end_effector", "tf": "torso_lift_link"}}}
        )


def test_bad_ranges_and_options(tmp_path, capsys, scenario):
    bag = record(tmp_path, "session", "ros1", scenario)
    map_file = write_map(tmp_path)
    ranges = tmp_path / "ranges.yaml"
    out = tmp_path / "demos.json"
    ranges.write_text(yaml.safe_dump([{"name": "x", "start": 3.0, "end": 2.0}]))
    code, _, err = run(capsys, "import-bag", bag, "-m", map_file, "-o", out, "--split", ranges)
    assert (
        code == 2 and err.startswith(f"imitrec: {ranges}: [0]: ") and "must be after start" in err
    )
    ranges.write_text(
        yaml.safe_dump(
            [{"name": "x", "start": 50.0, "end": 60.0}, {"name": "y", "start": 1, "end": 2}]
        )
    )
    code, _, err = run(capsys, "import-bag", bag, "-m", map_file, "-o", out, "--split", ranges)
    assert code == 2 and err.startswith(f"imitrec: {ranges}: [0]: range 'x'")
    code, _, err = run(capsys, "import-bag", bag, "-m", map_file, "-o", out, "--rate", "0")
    assert code == 2 and err.startswith("imitrec: --rate: must be more than 0 ")
    assert len(err.splitlines()) == 1
    code, _, err = run(capsys, "import-bag", bag, "-m", map_file, "-o", tmp_path / "no" / "d.json")
    assert code == 2 and "no directory" in err
    # two bags of the same name
    twin = record(tmp_path / "twin", "session", "mcap", scenario)
    code, _, err = run(capsys, "import-bag", bag, twin, "-m", map_file, "-o", out)
    assert code == 2 and "a second demonstration named 'session'" in err
    assert not out.exists()


def test_one_bag_is_a_file_of_one_demonstration_joined_with_another(tmp_path, capsys, scenario):
    """A bag of one demonstration (no --split) is imported, as import-hdf5 imports a
    robosuite file of one; fitting needs two, so two such files are joined and fitted."""
    map_file = write_map(tmp_path)
    singles = []
    for name, storage in (("first", "ros1"), ("second", "mcap")):
        bag = record(tmp_path / name, name, storage, scenario)
        out = tmp_path / f"{name}.json"
        code, _, err = run(capsys, "import-bag", bag, "-m", map_file, "-o", out)
        assert code == 0, err
        assert [d.name for d in load_demonstrations(out).demonstrations] == [name]
        singles.append(out)
    joined = tmp_path / "both.json"
    code, _, err = run(capsys, "join", *singles, "-o", joined)
    assert code == 0, err
    assert [d.name for d in load_demonstrations(joined).demonstrations] == ["first", "second"]
    scene = tmp_path / "scene.json"
    assert run(capsys, "make-scene", joined, "-o", scene)[0] == 0
    code, _, err = run(capsys, "reproduce", singles[0], scene)
    assert code == 2 and "too few demonstrations (need 2)" in err
    code, out, err = run(capsys, "reproduce", joined, scene)
    assert code == 0 and json.loads(out)["goal"], err


def test_entities_never_seen_together(tmp_path, scenario):
    late = bf.Scenario(gripper=scenario.gripper, marker_start=4.0, marker_gaps=[(4.0, 9.0)])
    bag = record(tmp_path, "late", "ros1", late)
    with pytest.raises(InputError, match="never seen on /ar_pose_marker"):
        import_bags([bag, bag], load_map(write_map(tmp_path)), BagOptions())
    # the saucer is gone before the mug shows up: never all at once
    early = bf.Scenario(gripper=scenario.gripper, marker_start=4.0, pose_end=3.0)
    bag = record(tmp_path, "early", "ros1", early)
    with pytest.raises(InputError) as error:
        import_bags([bag, bag], load_map(write_map(tmp_path)), BagOptions())
    assert str(error.value) == (
        f"{bag}: the entities are never all seen at the same time (hand 0.00 s to 6.00 s; "
        "mug 4.01 s to 5.94 s; saucer 0.30 s to 2.90 s)"
    )


# --------------------------------------------------------------------------- end to end


@pytest.mark.slow
def test_imported_bags_feed_reproduce(tmp_path, capsys):
    """Place the mug on the saucer: four bags, then ``imitrec reproduce`` on a new scene."""
    from imitrec.cli import _register, app

    _register()
    if "reproduce" not in {c.name for c in app.registered_commands}:
        pytest.skip("imitrec reproduce is not available")
    from imitrec.files import dumps, scene_to_dict
    from imitrec.scene import Scene

    rng = np.random.default_rng(3)
    bags = []
    for i in range(4):
        saucer = pose_from_xyz_yaw(
            [rng.uniform(0.55, 0.75), rng.uniform(-0.2, 0.2), -0.2475], rng.uniform(-0.3, 0.3)
        )
        start = pose_from_xyz_yaw(
            [rng.uniform(0.4, 0.6), rng.uniform(-0.3, 0.3), rng.uniform(-0.05, 0.05)],
            rng.uniform(-0.5, 0.5),
        )
        goal = pose_from_xyz_yaw(saucer[:3] + [0.0, 0.0, 0.0025 + 0.05 + 0.07], 0.0)
        scenario = bf.Scenario(gripper=bf.reach(start, goal), held=True, saucer=saucer)
        bags.append(
            record(tmp_path, f"demo-{i + 1}", ["ros1", "mcap", "sqlite3", "ros1"][i], scenario)
        )
    demos = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-bag", *bags, "-m", write_map(tmp_path), "-o", demos)
    assert code == 0, err
    hand = pose_from_xyz_yaw([0.45, 0.25, 0.05], 0.4)
    saucer = pose_from_xyz_yaw([0.8, -0.3, -0.2475], 1.2)
    scene = Scene(bf.FRAME, {"hand": hand, "mug": compose(hand, bf.GRASP), "saucer": saucer})
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(dumps(scene_to_dict(scene)))
    decision_file = tmp_path / "decision.json"
    code, _, err = run(capsys, "reproduce", demos, scene_file, "-o", decision_file)
    assert code == 0, err
    decision = json.loads(decision_file.read_text())
    assert decision["format"] == "imitrec/decision@1"
    assert decision["binding"].get("X") == "saucer"
    goal = np.array(decision["goal"]["mug"]["position"])
    assert np.linalg.norm(goal[:2] - saucer[:2]) < 0.01


def test_progress_bar_callback(capsys):
    from imitrec.commands.recordings import _progress_bar

    with _progress_bar(False) as progress:
        assert progress is None
    with _progress_bar(True) as progress:
        progress("a.bag", 0, 10)
        progress("a.bag", 10, 10)
