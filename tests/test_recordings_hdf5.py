"""``imitrec import-hdf5``: robomimic-layout files and robosuite recordings, against the truth."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("h5py")
pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).parent))

import h5py  # noqa: E402
import hdf5factory as hf  # noqa: E402

from imitrec.cli import main  # noqa: E402
from imitrec.files import load_demonstrations  # noqa: E402
from imitrec.poses import compose, relative_pose  # noqa: E402
from imitrec.recordings.hdf5 import Hdf5Options, import_hdf5, list_keys  # noqa: E402
from imitrec.recordings.hdf5_mapping import hdf5_map_from_dict, load_hdf5_map  # noqa: E402

TIGHT = 1e-9

OBS_MAP = {
    "frame": "world",
    "action": "reach_cube",
    "quaternion": "xyzw",
    "entities": {
        "gripper": {
            "kind": "end_effector",
            "position": "robot0_eef_pos",
            "orientation": "robot0_eef_quat",
            "opening": {"key": "robot0_gripper_qpos"},
        },
        "cube": {
            "kind": "object",
            "position": "object[0:3]",
            "orientation": "object[3:7]",
            "properties": {"category": "cube"},
        },
    },
}

STATES_MAP = {
    "frame": "world",
    "entities": {
        "gripper": {
            "kind": "end_effector",
            "site": "grip_site",
            "opening": {"joints": ["finger_left", "finger_right"]},
        },
        "cube": {"kind": "object", "body": "cube"},
    },
}


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write_map(directory: Path, data, name="map.yaml") -> Path:
    path = directory / name
    path.write_text(
        yaml.safe_dump(data, sort_keys=False) if name.endswith(".yaml") else json.dumps(data)
    )
    return path


def pose_error(got: np.ndarray, truth: np.ndarray) -> float:
    """Largest difference of positions and quaternions (q and -q are one rotation)."""
    position = np.abs(got[:, :3] - truth[:, :3]).max()
    same = np.abs(got[:, 3:] - truth[:, 3:]).max(axis=1)
    flipped = np.abs(got[:, 3:] + truth[:, 3:]).max(axis=1)
    return float(max(position, np.minimum(same, flipped).max()))


@pytest.fixture(scope="module")
def truths():
    rng = np.random.default_rng(7)
    return [hf.demonstration(rng, steps=30 + 5 * i) for i in range(4)]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, truths):
    root = tmp_path_factory.mktemp("hdf5")
    masks = {"train": ["demo_0", "demo_2", "demo_3"], "valid": ["demo_1"]}
    return root, hf.write(root / "demo.hdf5", truths, masks=masks)


def imported(capsys, root: Path, file: Path, data, *options, name="out.json"):
    out = root / name
    code, _, err = run(
        capsys, "import-hdf5", file, "--map", write_map(root, data), "-o", out, *options
    )
    assert code == 0, err
    return load_demonstrations(out), err


# --------------------------------------------------------------------------- observations


def test_observation_keys_and_slices_match_the_truth(recorded, truths, capsys):
    root, file = recorded
    demos, err = imported(capsys, root, file, OBS_MAP)
    assert "wrote 4 demonstrations" in err and "with openings" in err
    assert demos.frame == "world" and demos.action == "reach_cube"
    assert list(demos.entities) == ["gripper", "cube"]
    assert demos.entities["cube"].properties == {"category": "cube"}
    assert [d.name for d in demos.demonstrations] == ["demo_0", "demo_1", "demo_2", "demo_3"]
    for demo, truth in zip(demos.demonstrations, truths, strict=True):
        # control_freq 20 Hz from env_args, every step kept
        assert np.allclose(demo.times, truth.times, atol=TIGHT)
        assert pose_error(demo.poses["gripper"], truth.site()) < TIGHT
        assert pose_error(demo.poses["cube"], truth.cube) < TIGHT
        assert np.abs(demo.openings["gripper"] - truth.gap).max() < TIGHT


def test_both_quaternion_orders_and_matrices(recorded, truths, capsys):
    root, file = recorded
    wxyz = json.loads(json.dumps(OBS_MAP))
    wxyz["entities"]["cube"].update(orientation="cube_wxyz", quaternion="wxyz")
    demos, _ = imported(capsys, root, file, wxyz)
    assert pose_error(demos.demonstrations[1].poses["cube"], truths[1].cube) < TIGHT
    # the same key read in the other order is another rotation: the order matters
    wrong = json.loads(json.dumps(wxyz))
    wrong["entities"]["cube"]["quaternion"] = "xyzw"
    demos, _ = imported(capsys, root, file, wrong)
    assert pose_error(demos.demonstrations[1].poses["cube"], truths[1].cube) > 0.1
    matrix = json.loads(json.dumps(OBS_MAP))
    matrix["entities"]["cube"] = {"kind": "object", "matrix": "datagen_info/object_poses/cube"}
    demos, _ = imported(capsys, root, file, matrix)
    assert pose_error(demos.demonstrations[2].poses["cube"], truths[2].cube) < TIGHT


def test_a_moving_frame_an_offset_and_no_orientation(recorded, truths, capsys):
    root, file = recorded
    data = json.loads(json.dumps(OBS_MAP))
    data["frame"] = {
        "name": "base",
        "position": "robot0_base_pos",
        "orientation": "robot0_base_quat",
    }
    offset = np.array([0.0, 0.0, 0.05, 0.0, 0.0, np.sin(0.2), np.cos(0.2)])
    data["entities"]["cube"]["offset"] = {
        "position": offset[:3].tolist(),
        "orientation": offset[3:].tolist(),
    }
    data["entities"]["marker"] = {"kind": "object", "position": "object[7:10]"}
    demos, _ = imported(capsys, root, file, data)
    assert demos.frame == "base"
    truth = truths[0]
    base = np.broadcast_to(hf.BASE, truth.cube.shape)
    demo = demos.demonstrations[0]
    assert pose_error(demo.poses["gripper"], relative_pose(truth.site(), base)) < TIGHT
    cube = compose(relative_pose(truth.cube, base), np.broadcast_to(offset, truth.cube.shape))
    assert pose_error(demo.poses["cube"], cube) < TIGHT
    # no orientation key: the frame's axes
    marker = relative_pose(np.tile([1, 1, 1, 0, 0, 0, 1.0], (truth.steps, 1)), base)
    assert np.abs(demo.poses["marker"] - marker).max() < TIGHT


def test_masks_names_numbers_and_ranges(recorded, capsys):
    root, file = recorded

    def names(*options):
        demos, _ = imported(capsys, root, file, OBS_MAP, *options)
        return [d.name for d in demos.demonstrations]

    assert names("--mask", "train") == ["demo_0", "demo_2", "demo_3"]
    assert names("--demos", "demo_3,1") == ["demo_1", "demo_3"]
    assert names("--demos", "1-2") == ["demo_1", "demo_2"]
    assert names("--mask", "train", "--demos", "0-2") == ["demo_0", "demo_2"]


def test_rate_resamples_on_the_steps_and_between_them(recorded, truths, capsys):
    root, file = recorded
    demos, _ = imported(capsys, root, file, OBS_MAP, "--rate", "10")
    demo, truth = demos.demonstrations[0], truths[0]
    assert np.allclose(np.diff(demo.times)[:-1], 0.1) and demo.times[-1] == truth.times[-1]
    every_other = truth.site()[::2]
    assert pose_error(demo.poses["gripper"][: len(every_other)], every_other) < TIGHT
    # 7 Hz falls between the steps: the cube moves at constant velocities, so the
    # interpolated pose is the truth there too
    demos, _ = imported(capsys, root, file, OBS_MAP, "--rate", "7")
    demo = demos.demonstrations[0]
    s = demo.times / truth.times[-1]
    expected = truth.cube[0, :3] + np.outer(s, truth.cube[-1, :3] - truth.cube[0, :3])
    assert np.abs(demo.poses["cube"][:, :3] - expected).max() < TIGHT
    from scipy.spatial.transform import Rotation, Slerp

    slerp = Slerp(truth.times, Rotation.from_quat(truth.cube[:, 3:]))
    quat = np.concatenate([expected, slerp(demo.times).as_quat()], axis=1)
    assert pose_error(demo.poses["cube"], quat) < TIGHT


def test_split_standstill_and_ranges(tmp_path, capsys):
    rng = np.random.default_rng(2)
    truths = [hf.demonstration(rng, steps=100, still=30) for _ in range(2)]
    file = hf.write(tmp_path / "still.hdf5", truths)
    demos, _ = imported(
        capsys, tmp_path, file, OBS_MAP, "--split", "standstill", "--standstill-duration", "0.5"
    )
    assert [d.name for d in demos.demonstrations] == ["demo_0-01", "demo_1-01"]
    demo = demos.demonstrations[0]
    # the motion runs from the last still step (29) to the first still one (70)
    assert len(demo.times) == 42
    assert pose_error(demo.poses["gripper"], truths[0].site()[29:71]) < TIGHT
    assert np.abs(demo.openings["gripper"] - truths[0].gap[29:71]).max() < TIGHT
    ranges = tmp_path / "ranges.yaml"
    ranges.write_text(
        yaml.safe_dump(
            [
                {"name": "a", "start": 1.0, "end": 2.0},
                {"name": "b", "start": 0.5, "end": 4.0, "bag": "demo_1"},
            ]
        )
    )
    demos, _ = imported(capsys, tmp_path, file, OBS_MAP, "--split", ranges)
    assert [d.name for d in demos.demonstrations] == ["demo_0-a", "demo_1-a", "b"]
    assert pose_error(demos.demonstrations[2].poses["cube"], truths[1].cube[10:81]) < TIGHT


def test_several_files_are_prefixed_and_the_api_matches(recorded, truths, tmp_path, capsys):
    root, file = recorded
    other = hf.write(tmp_path / "other.hdf5", truths[:2])
    demos, _ = imported(capsys, tmp_path, file, OBS_MAP, name="two.json")
    out = tmp_path / "both.json"
    code, _, err = run(
        capsys, "import-hdf5", file, other, "-m", write_map(tmp_path, OBS_MAP), "-o", out
    )
    assert code == 0, err
    both = load_demonstrations(out)
    assert [d.name for d in both.demonstrations][-2:] == ["other-demo_0", "other-demo_1"]
    calls = []
    api = import_hdf5(
        [file],
        hdf5_map_from_dict(OBS_MAP),
        Hdf5Options(mask="train"),
        progress=lambda s, d, t: calls.append((d, t)),
    )
    assert [d.name for d in api.demonstrations] == ["demo_0", "demo_2", "demo_3"]
    assert calls[0] == (0, 3) and calls[-1] == (3, 3)
    assert np.allclose(api.demonstrations[1].poses["cube"], demos.demonstrations[2].poses["cube"])


# --------------------------------------------------------------------------- robosuite states


@pytest.mark.parametrize("model", ["attribute", "folder"])
def test_states_by_forward_kinematics_without_meshes(tmp_path, truths, capsys, model):
    file = hf.write(tmp_path / "demo.hdf5", truths, obs=False, model=model)
    demos, _ = imported(capsys, tmp_path, file, STATES_MAP)
    for demo, truth in zip(demos.demonstrations, truths, strict=True):
        assert pose_error(demo.poses["gripper"], truth.site()) < TIGHT
        assert pose_error(demo.poses["cube"], truth.cube) < TIGHT
        assert np.abs(demo.openings["gripper"] - truth.gap).max() < TIGHT


def test_states_frames_between_and_the_time_column(tmp_path, truths, capsys):
    # raw robosuite: env_info without control_freq; the states' time column gives dt
    file = hf.write(tmp_path / "raw.hdf5", truths, obs=False, control_freq=None, env_key="env_info")
    data = json.loads(json.dumps(STATES_MAP))
    data["frame"] = {"name": "base", "body": "base"}
    data["entities"]["gripper"]["opening"] = {"between": ["left_tip", "right_tip"]}
    data["entities"]["arm"] = {"kind": "object", "body": "arm"}
    demos, _ = imported(capsys, tmp_path, file, data)
    truth, demo = truths[3], demos.demonstrations[3]
    assert np.allclose(demo.times, truth.times, atol=TIGHT)
    base = np.broadcast_to(hf.BASE, truth.cube.shape)
    assert pose_error(demo.poses["cube"], relative_pose(truth.cube, base)) < TIGHT
    assert pose_error(demo.poses["arm"], relative_pose(truth.arm_pose(), base)) < TIGHT
    assert np.abs(demo.openings["gripper"] - (2 * hf.FINGER_Y + truth.gap)).max() < TIGHT
    # one model for every demonstration from --model
    bare = hf.write(tmp_path / "bare.hdf5", truths, obs=False, model=None)
    xml = tmp_path / "model.xml"
    xml.write_text(hf.XML)
    demos, _ = imported(capsys, tmp_path, bare, STATES_MAP, "--model", xml)
    assert pose_error(demos.demonstrations[0].poses["cube"], truths[0].cube) < TIGHT


def _jittered(truths):
    """The truths with robosuite's Sawyer time column: steps of 0.010 to 0.024 s."""
    rng = np.random.default_rng(3)
    out = []
    for truth in truths:
        steps = rng.choice([0.010, 0.012, 0.024], size=truth.steps - 1, p=[0.7, 0.2, 0.1])
        out.append(replace(truth, clock=np.concatenate([[0.01], 0.01 + np.cumsum(steps)])))
    return out


def test_a_time_column_with_jitter_is_used_as_it_is(tmp_path, truths, capsys):
    # no control_freq, states [time, qpos, qvel] with the Sawyer's jitter: no --dt needed
    jittered = _jittered(truths)
    file = hf.write(tmp_path / "raw.hdf5", jittered, control_freq=None, env_key="env_info")
    for data in (STATES_MAP, OBS_MAP):  # read from the states or from observations
        demos, err = imported(capsys, tmp_path, file, data)
        assert "warning" not in err  # nothing interpolated, no gap
        for demo, truth in zip(demos.demonstrations, jittered, strict=True):
            np.testing.assert_allclose(demo.times, truth.times - truth.times[0], atol=1e-12)
            assert pose_error(demo.poses["cube"], truth.cube) < TIGHT
    code, out, _ = run(capsys, "import-hdf5", file, "--list-keys")
    assert "time step: 0.01-0.024 s (the time column of states, kept as it is)" in out
    # --rate resamples from the samples' own times
    demos, _ = imported(capsys, tmp_path, file, STATES_MAP, "--rate", "10")
    truth, demo = jittered[0], demos.demonstrations[0]
    assert np.allclose(np.diff(demo.times)[:-1], 0.1)
    middle = len(demo.times) // 2
    expected = np.interp(demo.times[middle], truth.times - truth.times[0], truth.cube[:, 0])
    assert abs(demo.poses["cube"][middle, 0] - expected) < 1e-6


def test_two_robots_with_a_map_each_and_files_of_one_demonstration(tmp_path, truths, capsys):
    # the same scene recorded by two "robots" whose models name the gripper differently
    first = hf.write(tmp_path / "a" / "demo.hdf5", truths[:2], obs=False)
    second = hf.write(tmp_path / "b" / "demo.hdf5", truths[2:3], obs=False)
    other = json.loads(json.dumps(STATES_MAP))
    other["entities"]["gripper"]["opening"] = {"between": ["left_tip", "right_tip"]}
    maps = [write_map(tmp_path, STATES_MAP, "a.yaml"), write_map(tmp_path, other, "b.yaml")]
    out = tmp_path / "both.json"
    argv = ["import-hdf5", first, second, "-m", maps[0], "-m", maps[1], "-o", out]
    code, _, err = run(capsys, *argv)
    assert code == 0, err
    demos = load_demonstrations(out)
    # robosuite calls every file demo.hdf5: the folders tell them apart
    assert [d.name for d in demos.demonstrations] == ["a-demo_0", "a-demo_1", "b-demo_0"]
    assert pose_error(demos.demonstrations[2].poses["cube"], truths[2].cube) < TIGHT
    # a file of a single demonstration is written, and joined with another
    single = tmp_path / "single.json"
    code, _, err = run(capsys, "import-hdf5", second, "-m", maps[1], "-o", single)
    assert code == 0 and "wrote 1 demonstrations" in err
    pair = tmp_path / "pair.json"
    code, _, err = run(capsys, "import-hdf5", first, "-m", maps[0], "-o", pair)
    joined = tmp_path / "joined.json"
    code, _, err = run(capsys, "join", pair, single, "-o", joined)
    assert code == 0, err
    # the names repeat (demo_0 in both): each is prefixed with its file's stem
    names = [d.name for d in load_demonstrations(joined).demonstrations]
    assert names == ["pair-demo_0", "pair-demo_1", "single-demo_0"]
    np.testing.assert_array_equal(
        load_demonstrations(joined).demonstrations[2].poses["cube"],
        load_demonstrations(single).demonstrations[0].poses["cube"],
    )


def test_maps_and_files_that_disagree_are_named(tmp_path, truths, capsys):
    file = hf.write(tmp_path / "demo.hdf5", truths[:2], obs=False)
    renamed = json.loads(json.dumps(STATES_MAP))
    renamed["entities"]["block"] = renamed["entities"].pop("cube")
    maps = [write_map(tmp_path, STATES_MAP, "a.yaml"), write_map(tmp_path, renamed, "b.yaml")]
    out = tmp_path / "out.json"
    code, _, err = run(capsys, "import-hdf5", file, file, "-m", maps[0], "-m", maps[1], "-o", out)
    assert code == 2 and err.count("\n") == 1 and not out.exists()
    assert err.startswith(f"imitrec: {maps[1]}: entities: names 'block', which {maps[0]} does not")
    code, _, err = run(capsys, "import-hdf5", file, "-m", maps[0], "-m", maps[1], "-o", out)
    assert code == 2 and "2 maps for 1 files: give one, or one per file" in err
    one = tmp_path / "one.json"
    two = tmp_path / "two.json"
    assert run(capsys, "import-hdf5", file, "-m", maps[0], "-o", one)[0] == 0
    assert run(capsys, "import-hdf5", file, "-m", maps[1], "-o", two)[0] == 0
    code, _, err = run(capsys, "join", one, two, "-o", out)
    assert code == 2 and err.count("\n") == 1 and not out.exists()
    assert err.startswith(
        f"imitrec: {two}: entities: has 'block', which {one} has not; lacks 'cube'"
    )


def test_list_keys_shows_what_a_map_needs(recorded, capsys):
    root, file = recorded
    code, out, err = run(capsys, "import-hdf5", file, "--list-keys")
    assert code == 0, err
    assert "4 demonstrations (demo_0 to demo_3), 150 steps" in out
    assert "time step: 0.05 s (control_freq 20 Hz in data's env_args)" in out
    assert "masks: train (3), valid (1)" in out
    assert "obs/object" in out and "(10,)" in out and "obs/robot0_eef_quat" in out
    assert "sites (3): grip_site, left_tip, right_tip" in out
    assert "finger_left, finger_right" in out
    assert list_keys(file) == out.rstrip("\n")


# --------------------------------------------------------------------------- errors


def _changed(data, path, value):
    data = json.loads(json.dumps(data))
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


MAP_ERRORS = [
    (("quaternion",), None, "entities.gripper.quaternion: missing: give the quaternion order"),
    (("entities", "cube", "position"), "object[0:4]", "takes 3 columns; object[0:4] gives 4"),
    (("entities", "cube", "body"), "cube", "give one source, not position and body"),
    (("entities", "cube", "opening"), {"key": "x"}, "only an end_effector has an opening"),
    (("entities", "gripper"), {"kind": "object", "site": "s"}, "no entity of kind end_effector"),
    (("entities", "cube", "color"), "red", "entities.cube.color: unknown field"),
    (("entities", "cube", "position"), "object[3:3]", "empty range of columns"),
    (("entities", "gripper", "opening"), {"joints": ["a", "b"], "weights": [1]}, "1 weights"),
    (("quaternion",), "zyxw", "quaternion: "),
]


@pytest.mark.parametrize(("path", "value", "message"), MAP_ERRORS)
def test_bad_maps_fail_before_the_file_is_opened(tmp_path, capsys, path, value, message):
    out = tmp_path / "out.json"
    map_file = write_map(tmp_path, _changed(OBS_MAP, path, value))
    code, _, err = run(capsys, "import-hdf5", tmp_path / "absent.hdf5", "-m", map_file, "-o", out)
    assert code == 2 and err.startswith(f"imitrec: {map_file}: ") and message in err, err
    assert err.count("\n") == 1 and not out.exists()


def _edit(path: Path, edit) -> Path:
    with h5py.File(path, "a") as file:
        edit(file)
    return path


def _copy(recorded, tmp_path, edit=None) -> Path:
    _, file = recorded
    target = tmp_path / "copy.hdf5"
    target.write_bytes(file.read_bytes())
    return _edit(target, edit) if edit else target


def _replace(key, values):
    def edit(file):
        del file[key]
        file[key] = values

    return edit


FILE_ERRORS = [
    (
        lambda f: f.__delitem__("data/demo_2/obs/object"),
        {},
        "data/demo_2/obs/object: no such key (obs holds: cube_wxyz, robot0_base_pos",
    ),
    (
        _replace("data/demo_1/obs/object", np.zeros((35, 5))),
        {},
        "data/demo_1/obs/object: has 5 columns; object[3:7] needs columns 3 to 6",
    ),
    (
        _replace("data/demo_0/obs/robot0_eef_pos", np.zeros((30, 2))),
        {},
        "data/demo_0/obs/robot0_eef_pos: has 2 columns, a position 3",
    ),
    (
        _replace("data/demo_0/obs/robot0_eef_pos", np.full((30, 3), np.nan)),
        {},
        "data/demo_0/obs/robot0_eef_pos: not finite at step 0",
    ),
    (
        _replace("data/demo_0/obs/robot0_eef_quat", np.zeros((30, 4))),
        {},
        "data/demo_0/obs/robot0_eef_quat: a zero quaternion at step 0",
    ),
    (
        _replace("data/demo_0/obs/robot0_eef_pos", np.zeros((31, 3))),
        {},
        "data/demo_0/obs/robot0_eef_quat: has 30 steps, obs/robot0_eef_pos has 31",
    ),
    (
        _replace("data/demo_0/obs/robot0_gripper_qpos", np.zeros((30, 3))),
        {},
        "data/demo_0/obs/robot0_gripper_qpos: has 3 columns and the opening 0 weights",
    ),
    (
        lambda f: (
            [f["data"].attrs.__delitem__("env_args")]
            + [f["data"][n].__delitem__("states") for n in list(f["data"])]
        ),
        {},
        "data: holds no time step (no control_freq in the attributes env_args or env_info, "
        "no time column in states)",
    ),
    (None, {"mask": "test"}, "--mask: no mask 'test' (masks: train, valid)"),
    (None, {"demos": "demo_9"}, "--demos: no demonstration 'demo_9'"),
    (None, {"demos": "7-9"}, "--demos: no demonstration numbered 7-9 (the file holds 4: demo_0"),
]


@pytest.mark.parametrize(("edit", "options", "message"), FILE_ERRORS)
def test_bad_files_name_the_file_the_demonstration_and_the_key(
    recorded, tmp_path, capsys, edit, options, message
):
    file = _copy(recorded, tmp_path, edit)
    out = tmp_path / "out.json"
    argv = [f"--{k}={v}" for k, v in options.items()]
    code, _, err = run(
        capsys, "import-hdf5", file, "-m", write_map(tmp_path, OBS_MAP), "-o", out, *argv
    )
    assert code == 2 and err.startswith(f"imitrec: {file}: ") and message in err, err
    assert err.count("\n") == 1 and not out.exists()


def test_bad_states_and_models(tmp_path, truths, capsys):
    out = tmp_path / "out.json"

    def fails(file, data, message, *options):
        code, _, err = run(
            capsys, "import-hdf5", file, "-m", write_map(tmp_path, data), "-o", out, *options
        )
        assert code == 2 and message in err and err.count("\n") == 1, err
        assert not out.exists()

    file = hf.write(tmp_path / "s.hdf5", truths[:2], obs=False)
    fails(
        file,
        _changed(STATES_MAP, ("entities", "cube", "body"), "cub"),
        f"imitrec: {file}: data/demo_0: model: no body 'cub' in the model; did you mean cube?",
    )
    fails(
        file,
        _changed(STATES_MAP, ("entities", "gripper", "opening"), {"joints": ["cube_joint"]}),
        "joint 'cube_joint' is a free joint: an opening takes slide or hinge joints",
    )
    fails(
        file,
        _changed(STATES_MAP, ("entities", "gripper", "opening"), {"between": ["left_tip", "x"]}),
        "no body or site 'x' in the model",
    )
    _edit(file, _replace("data/demo_1/states", np.zeros((35, 20))))
    fails(
        file,
        STATES_MAP,
        f"imitrec: {file}: data/demo_1/states: has 20 columns per step; the model (nq=13, "
        "nv=12) needs [time, qpos, qvel] = 26 columns",
    )
    _edit(file, lambda f: f["data/demo_0"].attrs.__setitem__("model_file", "<mujoco><bad"))
    fails(file, STATES_MAP, f"imitrec: {file}: data/demo_0: model_file: cannot read the model XML")
    _edit(file, lambda f: f["data/demo_0"].attrs.__setitem__("model_file", "gone.xml"))
    fails(file, STATES_MAP, "model_file: names 'gone.xml', which is neither MuJoCo XML nor a file")
    bare = hf.write(tmp_path / "bare.hdf5", truths[:2], obs=False, model=None)
    fails(bare, STATES_MAP, "data/demo_0: no MuJoCo model: no model_file attribute")
    fails(tmp_path / "none.hdf5", STATES_MAP, "none.hdf5: no such file")
    text = tmp_path / "text.hdf5"
    text.write_text("not hdf5")
    fails(text, STATES_MAP, f"imitrec: {text}: not a readable HDF5 file")
    with h5py.File(tmp_path / "flat.hdf5", "w") as flat:
        flat["x"] = np.zeros(3)
    fails(tmp_path / "flat.hdf5", STATES_MAP, "no group 'data' (not robomimic's layout")


def test_command_line_usage_errors(recorded, tmp_path, capsys):
    root, file = recorded
    code, _, err = run(capsys, "import-hdf5", file)
    assert code == 2 and "give -o DEMOS, and --map MAP unless the files are robosuite" in err
    map_file = write_map(tmp_path, OBS_MAP)
    for option, expected in (("--rate", "must be more than 0 "), ("--dt", "must be positive")):
        code, _, err = run(capsys, "import-hdf5", file, "-m", map_file, "-o", "x.json", option, "0")
        assert code == 2 and err.startswith(f"imitrec: {option}: {expected}")
        assert len(err.splitlines()) == 1
    code, _, err = run(
        capsys, "import-hdf5", file, "-m", map_file, "-o", tmp_path / "no" / "x.json"
    )
    assert code == 2 and "no directory" in err


def test_negative_openings_are_clipped_with_a_warning(recorded, tmp_path, capsys):
    file = _copy(recorded, tmp_path)
    data = _changed(
        OBS_MAP,
        ("entities", "gripper", "opening"),
        {"key": "robot0_gripper_qpos", "weights": [-1, 1]},
    )
    demos, err = imported(capsys, tmp_path, file, data)
    assert "the opening (robot0_gripper_qpos) is negative at 30 steps" in err
    assert (demos.demonstrations[0].openings["gripper"] == 0).all()
    assert load_hdf5_map(write_map(tmp_path, data, "m.json")).entities[
        "gripper"
    ].opening.weights == [-1, 1]


# --------------------------------------------------------------------------- end to end


def test_imported_file_feeds_leave_one_out(tmp_path, capsys):
    """Reach 5 cm above a resting cube: import, then ``imitrec leave-one-out`` finds the cube."""
    rng = np.random.default_rng(11)
    truths = [hf.demonstration(rng, steps=40) for _ in range(6)]
    for truth in truths:
        truth.cube[:] = truth.cube[0]
    file = hf.write(tmp_path / "reach.hdf5", truths)
    with h5py.File(file, "a") as f:
        for i, truth in enumerate(truths):
            start, goal = truth.site()[0, :3], truth.cube[0, :3] + [0.0, 0.0, 0.05]
            key = f"data/demo_{i}/obs/robot0_eef_pos"
            del f[key]
            f[key] = start + np.linspace(0, 1, truth.steps)[:, None] * (goal - start)
    data = _changed(OBS_MAP, ("entities", "gripper", "opening"), None)
    demos = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-hdf5", file, "-m", write_map(tmp_path, data), "-o", demos)
    assert code == 0, err
    code, out, err = run(capsys, "leave-one-out", demos, "--methods", "paper", "--json")
    assert code == 0, err
    (result,) = json.loads(out)["results"]
    assert {t["template"] for t in result["trials"]} == {"gripper_relative_to_X"}
    assert result["median_error"] < 0.03


def test_dt_when_the_file_holds_none_and_over_the_files(tmp_path, truths, capsys):
    file = hf.write(tmp_path / "nofreq.hdf5", truths[:2], control_freq=None, states=False)
    demos, _ = imported(capsys, tmp_path, file, OBS_MAP, "--dt", "0.1")
    assert np.allclose(demos.demonstrations[0].times, np.arange(truths[0].steps) * 0.1)
    file = hf.write(tmp_path / "freq.hdf5", truths[:2])
    demos, err = imported(capsys, tmp_path, file, OBS_MAP, "--dt", "0.1")
    assert "--dt 0.1 s overrides the file's 0.05 s per step" in err
    assert demos.demonstrations[1].times[-1] == pytest.approx((truths[1].steps - 1) * 0.1)
