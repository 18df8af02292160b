"""``imitrec import-bag`` with the opening from ``sensor_msgs/JointState``: whole tasks."""

from __future__ import annotations

import copy
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).parent))

import bagfactory as bf  # noqa: E402

from imitrec.cli import main  # noqa: E402
from imitrec.files import dumps, load_demonstrations, scene_to_dict  # noqa: E402
from imitrec.poses import compose, inverse, pose_from_xyz_yaw  # noqa: E402
from imitrec.scene import Scene  # noqa: E402

pytest.importorskip("rosbags")

OPEN, ON_MUG = 0.085, 0.064
#: When the fingers close on the mug and open over the saucer (seconds of the bag).
CLOSE, RELEASE = (2.7, 3.2), (6.1, 6.5)
#: The mug's centre above the saucer once put down.
MUG_ON_SAUCER = pose_from_xyz_yaw([0.0, 0.0, 0.05])
MAP = copy.deepcopy(bf.MAP)
MAP["entities"]["hand"]["opening"] = {"joint": "r_gripper_joint", "scale": 1.0}


def ramp(t: np.ndarray, span: tuple[float, float], start: float, end: float) -> np.ndarray:
    s = np.clip((t - span[0]) / (span[1] - span[0]), 0.0, 1.0)
    return start + (end - start) * s**2 * (3 - 2 * s)


@dataclass
class PickAndPlace(bf.Scenario):
    """The whole task: reach the mug, close, carry it onto the saucer, open, withdraw."""

    def __post_init__(self):
        at_mug = compose(self.mug, inverse(bf.GRASP))
        self.placed = compose(self.saucer, MUG_ON_SAUCER)
        at_saucer = compose(self.placed, inverse(bf.GRASP))
        away = compose(at_saucer, pose_from_xyz_yaw([0.0, 0.0, 0.12]))
        start = pose_from_xyz_yaw([0.45, -0.3, 0.05], 0.2)
        self.gripper = bf.smooth_path(
            [
                (0.5, start),
                (2.5, at_mug),
                (3.5, at_mug),
                (6.0, at_saucer),
                (6.8, at_saucer),
                (8.3, away),
                (9.0, away),
            ]  # fmt: skip
        )
        self.opening = lambda t: ramp(t, RELEASE, 0.0, OPEN - ON_MUG) + ramp(t, CLOSE, OPEN, ON_MUG)

    def truth(self, entity: str, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if entity != "mug":
            return super().truth(entity, t)
        out = np.tile(self.mug, (len(t), 1))
        held = (t >= CLOSE[1]) & (t <= RELEASE[0])
        hand = self.gripper(t[held])
        out[held] = compose(hand, np.broadcast_to(bf.GRASP, hand.shape))
        out[t > RELEASE[0]] = compose(self.gripper(np.array([RELEASE[0]])), bf.GRASP)[0]
        return out


def scenario(rng: np.random.Generator) -> PickAndPlace:
    mug = pose_from_xyz_yaw([rng.uniform(0.5, 0.65), rng.uniform(-0.25, -0.05), -0.22],
                            rng.uniform(-1, 1))  # fmt: skip
    saucer = pose_from_xyz_yaw([rng.uniform(0.55, 0.75), rng.uniform(0.05, 0.25), -0.245],
                               rng.uniform(-1, 1))  # fmt: skip
    return PickAndPlace(gripper=None, duration=9.0, mug=mug, saucer=saucer)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write_map(directory: Path, data=None) -> Path:
    path = directory / "map.yaml"
    path.write_text(yaml.safe_dump(MAP if data is None else data))
    return path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Four recordings of the whole task (ROS 1, mcap, sqlite3, ROS 1) and their scenarios."""
    root = tmp_path_factory.mktemp("whole")
    rng = np.random.default_rng(17)
    scenarios = [scenario(rng) for _ in range(4)]
    bags = []
    for i, (fmt, s) in enumerate(zip(["ros1", "mcap", "sqlite3", "ros1"], scenarios, strict=True)):
        path = root / (f"take-{i + 1}.bag" if fmt == "ros1" else f"take-{i + 1}")
        bags.append(bf.write_bag(path, fmt, s))
    return root, bags, scenarios


@pytest.mark.slow
def test_the_opening_comes_from_the_gripper_joint(recorded, capsys, tmp_path):
    root, bags, scenarios = recorded
    out = tmp_path / "demos.json"
    code, _, err = run(capsys, "import-bag", *bags, "-m", write_map(root), "-o", out)
    assert code == 0, err
    demos = load_demonstrations(out)
    assert demos.has_openings
    start = json.loads(out.read_text())  # every sample carries the opening
    assert all("opening" in s for d in start["demonstrations"] for s in d["samples"])
    for demo, s in zip(demos.demonstrations, scenarios, strict=True):
        opening = demo.openings["hand"]
        # the grid starts where every entity is known: at the saucer's first message
        truth = s.opening(demo.times + s.pose_start + 0.003)
        assert np.abs(opening - truth).max() < 2e-3  # interpolated between 30 Hz samples


def test_a_recorded_whole_task_becomes_a_plan(recorded, capsys, tmp_path):
    root, bags, _ = recorded
    demos = tmp_path / "demos.json"
    assert run(capsys, "import-bag", *bags, "-m", write_map(root), "-o", demos)[0] == 0
    rng = np.random.default_rng(99)
    new = scenario(rng)
    hand = pose_from_xyz_yaw([0.45, 0.0, 0.05], 0.3)
    scene = Scene(bf.FRAME, {"hand": hand, "mug": new.mug, "saucer": new.saucer})
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(dumps(scene_to_dict(scene)))
    code, out, err = run(capsys, "reproduce", demos, scene_file)
    assert code == 0, err
    plan = json.loads(out)
    assert [(s["held"], s["grip"]) for s in plan["steps"]] == [
        (None, "close"), ("mug", "open"), (None, None)
    ]  # fmt: skip
    grasp_at = compose(new.mug, inverse(bf.GRASP))[:3]
    assert np.linalg.norm(np.array(plan["steps"][0]["goal"]["hand"]["position"]) - grasp_at) < 0.01
    mug = np.array(plan["steps"][1]["goal"]["mug"]["position"])
    assert np.linalg.norm(mug - new.placed[:3]) < 0.01


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: m["entities"]["hand"]["opening"].update(joint="l_gripper_joint"),
         "hand.opening: joint l_gripper_joint never appears on /joint_states "
         "(joints seen: r_elbow_flex_joint, r_gripper_joint)"),
        (lambda m: m["entities"]["hand"]["opening"].update(topic="/gripper/joints"),
         "entity hand: no topic /gripper/joints in the bag for the opening"),
    ],
)  # fmt: skip
def test_a_joint_or_topic_that_is_not_recorded(recorded, capsys, tmp_path, change, message):
    root, bags, _ = recorded
    data = copy.deepcopy(MAP)
    change(data)
    out = tmp_path / "demos.json"
    code, stdout, err = run(capsys, "import-bag", *bags[:2], "-m", write_map(tmp_path, data),
                            "-o", out)  # fmt: skip
    assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1
    assert message in err and str(bags[0]) in err
    assert not out.exists()


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: m["entities"]["mug"].update(opening={"joint": "j"}),
         "entities.mug.opening: only an end_effector has an opening"),
        (lambda m: m["entities"]["hand"]["opening"].update(scale=0),
         "entities.hand.opening.scale: Input should be greater than 0"),
        (lambda m: m["entities"]["hand"]["opening"].pop("joint"),
         "entities.hand.opening.joint: missing field"),
        (lambda m: m["entities"]["hand"]["opening"].update(gain=2),
         "entities.hand.opening.gain: unknown field"),
    ],
)  # fmt: skip
def test_bad_openings_in_the_map(recorded, capsys, tmp_path, change, message):
    _, bags, _ = recorded
    data = copy.deepcopy(MAP)
    change(data)
    map_file = write_map(tmp_path, data)
    code, _, err = run(capsys, "import-bag", *bags[:2], "-m", map_file, "-o", tmp_path / "o.json")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"{map_file}: {message}" in err
