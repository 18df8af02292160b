"""``import-hdf5`` knows robosuite's recordings: no map, every version's names, the base frame.

The files are hdf5factory's tabletop with robosuite's names and attributes (0.3's
``SawyerLift`` with ``base``/``grip_site`` and the Rethink fingertips, 1.0's ``Lift``
with ``robot0_base``/``gripper0_grip_site`` and the Panda's fingers), so every pose
is checked against the closed-form truth; files robosuite itself writes are
checked against the simulator in ``tests/test_robosuite.py``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("h5py")
pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).parent))

import h5py  # noqa: E402
import hdf5factory as hf  # noqa: E402

from imitrec.cli import main  # noqa: E402
from imitrec.files import load_demonstrations  # noqa: E402
from imitrec.poses import relative_pose  # noqa: E402
from imitrec.recordings.robosuite_files import recording_info  # noqa: E402

# robosuite 0.3 (2018): no prefixes, the Rethink gripper's fingertips
NAMES_03 = {
    '"base"': '"base"',
    '"grip_site"': '"grip_site"',
    '"left_finger"': '"r_gripper_l_finger_tip"',
    '"right_finger"': '"r_gripper_r_finger_tip"',
}
# robosuite 1.0 (2020): robot0_ and gripper0_ prefixes, the Panda's fingers
NAMES_10 = {
    '"base"': '"robot0_base"',
    '"grip_site"': '"gripper0_grip_site"',
    '"left_finger"': '"gripper0_leftfinger"',
    '"right_finger"': '"gripper0_rightfinger"',
}


def renamed(names: dict[str, str]) -> str:
    xml = hf.XML
    for old, new in names.items():
        xml = xml.replace(f"name={old}", f"name={new}")
    return xml


def robosuite_file(path: Path, truths, names, attrs: dict) -> Path:
    hf.write(path, truths, obs=False, control_freq=None)
    with h5py.File(path, "a") as file:
        data = file["data"]
        del data.attrs["env_args"]
        for key, value in attrs.items():
            data.attrs[key] = value
        for name in data:
            data[name].attrs["model_file"] = renamed(names)
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def truths():
    rng = np.random.default_rng(11)
    return [hf.demonstration(rng, steps=30 + 4 * i) for i in range(3)]


def _check_against_truth(demos, truths, dt):
    assert demos.frame == "base"
    assert demos.action == "Lift"
    assert set(demos.entities) == {"gripper", "cube"}
    assert demos.entities["cube"].properties["category"] == "cube"
    base = np.broadcast_to(hf.BASE, (1, 7))
    for demo, truth in zip(demos.demonstrations, truths, strict=True):
        assert np.allclose(np.diff(demo.times), dt)
        gripper = relative_pose(truth.site(), np.broadcast_to(base, truth.site().shape))
        cube = relative_pose(truth.cube, np.broadcast_to(base, truth.cube.shape))
        assert np.abs(demo.poses["gripper"][:, :3] - gripper[:, :3]).max() < 1e-9
        assert np.abs(np.abs((demo.poses["cube"][:, 3:] * cube[:, 3:]).sum(1)) - 1).max() < 1e-9
        assert np.abs(demo.poses["cube"][:, :3] - cube[:, :3]).max() < 1e-9
        # the fingers' bodies sit 2 * FINGER_Y apart at a gap of 0
        assert np.allclose(demo.openings["gripper"], truth.gap + 2 * hf.FINGER_Y)


def test_a_robosuite_03_recording_needs_no_map(tmp_path, truths, capsys):
    attrs = {"env": "SawyerLift", "repository_version": "0.1.0", "date": "10-24-2018"}
    file = robosuite_file(tmp_path / "demo.hdf5", truths, NAMES_03, attrs)
    out = tmp_path / "d.json"
    code, _, err = run(capsys, "import-hdf5", file, "--dt", "0.05", "-o", out)
    assert code == 0, err
    _check_against_truth(load_demonstrations(out), truths, 0.05)


def test_a_robosuite_10_recording_needs_no_map(tmp_path, truths, capsys):
    info = {"env_name": "Lift", "robots": "Panda", "control_freq": 20}
    attrs = {"env": "Lift", "env_info": json.dumps(info), "repository_version": "1.0.0"}
    file = robosuite_file(tmp_path / "demo.hdf5", truths, NAMES_10, attrs)
    out = tmp_path / "d.json"
    code, _, err = run(capsys, "import-hdf5", file, "-o", out)
    assert code == 0, err
    _check_against_truth(load_demonstrations(out), truths, 0.05)
    code, listing, _ = run(capsys, "import-hdf5", file, "--list-keys")
    assert "robosuite recording: Lift, Panda, robosuite 1.0.0: no map needed" in listing
    assert "gripper (site gripper0_grip_site" in listing


def test_recording_info_reads_every_version():
    assert recording_info({"env": "SawyerLift"}).robot == "Sawyer"
    assert recording_info({"env": "SawyerLift"}).environment == "Lift"
    info = recording_info({"env": "Stack", "env_info": json.dumps({"robots": ["Panda"]})})
    assert (info.environment, info.robot) == ("Stack", "Panda")
    assert recording_info({"env_args": "{}"}) is None


def test_what_cannot_be_recognised_says_so_in_one_line(tmp_path, truths, capsys):
    plain = hf.write(tmp_path / "plain.hdf5", truths)
    code, _, err = run(capsys, "import-hdf5", plain, "-o", tmp_path / "d.json")
    assert code == 2 and err.count("\n") == 1
    assert "not a robosuite recording" in err and "give --map" in err
    door = robosuite_file(tmp_path / "door.hdf5", truths, NAMES_10, {"env": "Door"})
    code, _, err = run(capsys, "import-hdf5", door, "--dt", "0.05", "-o", tmp_path / "d.json")
    assert code == 2 and err.count("\n") == 1
    assert "environment 'Door' has no built-in map" in err
    stack = robosuite_file(tmp_path / "stack.hdf5", truths, NAMES_10, {"env": "Stack"})
    code, _, err = run(capsys, "import-hdf5", stack, "--dt", "0.05", "-o", tmp_path / "d.json")
    assert code == 2 and err.count("\n") == 1
    assert "has no body for the cubeA (cubeA_main or cubeA)" in err
    assert not (tmp_path / "d.json").exists()
