"""robosuite itself: its recordings imported against its own observations, the executor, the
commands (``imitrec robosuite collect`` and ``run``) and their errors.

These need the robosuite extra (the project's venv installs it: ``make .venv/.installed``);
the message without it is tested with robosuite hidden.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imitrec.cli import main
from imitrec.errors import InputError
from imitrec.files import load_demonstrations
from imitrec.poses import compose

pytest.importorskip("h5py")
pytest.importorskip("mujoco")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- without the extra


def test_without_robosuite_the_commands_say_how_to_get_it(monkeypatch, tmp_path, capsys):
    for name in [m for m in sys.modules if m == "robosuite" or m.startswith("robosuite.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "robosuite", None)  # import robosuite raises ImportError
    demos = tmp_path / "d.json"
    demos.write_text("{}")
    for argv in (
        ("robosuite", "run", "Lift", demos),
        ("robosuite", "collect", "Lift", "--demos", "2", "-o", tmp_path / "d.hdf5"),
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == ""
        assert err.count("\n") == 1, err
        assert "needs robosuite 1.5.2 (pip install 'imitrec[robosuite]')" in err
    assert not (tmp_path / "d.hdf5").exists()


def test_errors_before_robosuite_is_needed(tmp_path, capsys):
    cases = [
        (("robosuite", "run", "Door", "d.json"), "unknown environment 'Door' (known: Lift,"),
        (("robosuite", "collect", "Lift", "--demos", "0", "-o", "x.hdf5"), "must be 1 to 500"),
        (("robosuite", "collect", "Lift"), "give -o demo.hdf5"),
        (("robosuite", "collect", "Lift", "-o", tmp_path / "no" / "x.hdf5"), "no directory"),
        (("robosuite", "run", "Lift", "d.json", "--episodes", "0"), "must be 1 to 10000"),
        (("robosuite", "run", "Lift", "d.json", "--method", "best"), "unknown method 'best'"),
    ]
    for argv, message in cases:
        code, _, err = run(capsys, *argv)
        assert code == 2 and message in err and err.count("\n") == 1, (argv, err)


# --------------------------------------------------------------------------- with robosuite

robosuite = pytest.importorskip("imitrec.robosuite")


@pytest.fixture(scope="module")
def suite():
    try:
        return robosuite.require()
    except InputError as error:
        pytest.skip(str(error))


def _recording(suite, environment: str, robot: str, folder: Path, steps: int = 12):
    """Two short episodes through robosuite's DataCollectionWrapper, gathered by its
    script; each episode's observations (robosuite's own) at every recorded state."""
    from robosuite.scripts.collect_human_demonstrations import gather_demonstrations_as_hdf5
    from robosuite.wrappers import DataCollectionWrapper

    from imitrec.robosuite.simulation import make_env

    env = make_env(environment, robot, seed=3)
    rng = np.random.default_rng(0)
    observations = []
    with contextlib.redirect_stdout(io.StringIO()):
        wrapped = DataCollectionWrapper(env, str(folder / "raw"))
        for _ in range(2):
            wrapped.reset()
            seen = [env._get_observations(force_update=True)]
            for _ in range(steps):
                action = np.concatenate([rng.uniform(-0.5, 0.5, 6), [rng.choice([-1.0, 1.0])]])
                wrapped.step(action)
                # robosuite's observables of the state recorded: after mj_step, MuJoCo's
                # frames are those of the state before the last substep until forward()
                env.sim.forward()
                seen.append(env._get_observations(force_update=True))
            observations.append(seen[:-1])  # the states are those before each action
        index = env.sim.model.body_name2id("robot0_base")
        base = np.concatenate(
            [env.sim.data.body_xpos[index], np.roll(env.sim.data.body_xquat[index], -1)]
        )
        wrapped.close()
        # a recording is kept only if successful: mark both so, as robosuite's script reads it
        for episode in sorted((folder / "raw").iterdir()):
            for state in episode.glob("state_*.npz"):
                data = dict(np.load(state, allow_pickle=True))
                data["successful"] = True
                np.savez(state, **data)
        gather_demonstrations_as_hdf5(str(folder / "raw"), str(folder), json.dumps({}))
    return folder / "demo.hdf5", observations, base


OBSERVED = {
    "Lift": {"cube": "cube"},
    "Stack": {"cubeA": "cubeA", "cubeB": "cubeB"},
    "PickPlaceCan": {"can": "Can"},
    "PickPlaceBread": {"bread": "Bread"},
    "NutAssemblySquare": {"nut": "SquareNut"},
    "NutAssemblyRound": {"nut": "RoundNut"},
}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("environment", "robot"),
    [(e, "Panda") for e in OBSERVED] + [("Lift", "Sawyer")],
)
def test_each_environments_recording_imports_with_robosuites_own_poses(
    suite, environment, robot, tmp_path, capsys
):
    file, observations, base = _recording(suite, environment, robot, tmp_path)
    out = tmp_path / "d.json"
    code, _, err = run(capsys, "import-hdf5", file, "-o", out)
    assert code == 0, err
    demos = load_demonstrations(out)
    assert demos.frame == "base" and demos.action == environment
    # gather_demonstrations_as_hdf5 lists the episode folders in the file system's order
    by_start = {}
    for seen in observations:
        by_start[tuple(np.round(seen[0]["robot0_eef_pos"], 6))] = seen
    for demo in demos.demonstrations:
        gripper_world = compose(
            np.broadcast_to(base, demo.poses["gripper"].shape), demo.poses["gripper"]
        )
        seen = by_start[tuple(np.round(gripper_world[0, :3], 6))]
        assert len(seen) == len(demo.times)
        eef = np.array([o["robot0_eef_pos"] for o in seen])
        assert np.abs(gripper_world[:, :3] - eef).max() < 1e-6
        eef_quat = np.array([o["robot0_eef_quat_site"] for o in seen])
        dots = np.abs((gripper_world[:, 3:] * eef_quat).sum(axis=1))
        assert np.abs(dots - 1).max() < 1e-6
        for entity, prefix in OBSERVED[environment].items():
            world = compose(np.broadcast_to(base, demo.poses[entity].shape), demo.poses[entity])
            assert np.abs(world[:, :3] - np.array([o[f"{prefix}_pos"] for o in seen])).max() < 1e-6
            quat = np.array([o[f"{prefix}_quat"] for o in seen])
            assert np.abs(np.abs((world[:, 3:] * quat).sum(axis=1)) - 1).max() < 1e-6
        fingers = np.array([o["robot0_gripper_qpos"] for o in seen])
        if robot == "Panda":  # the finger bodies slide with the joints
            assert np.abs(demo.openings["gripper"] - (fingers[:, 0] - fingers[:, 1])).max() < 1e-6
        else:  # the Rethink fingertips: wider by their own offsets, opening as the joints open
            assert np.corrcoef(demo.openings["gripper"], fingers[:, 0] - fingers[:, 1])[0, 1] > 0.99


def test_the_executor_reaches_a_known_goal(suite):
    from imitrec.robosuite.execute import OPEN, Executor
    from imitrec.robosuite.simulation import View, make_env

    env = make_env("Lift", "Panda", seed=5)
    env.reset()
    view = View(env)
    start = view.gripper()
    goal = start.copy()
    goal[:3] += [0.08, -0.06, -0.05]
    goal[3:] = (Rotation.from_euler("z", 0.4) * Rotation.from_quat(start[3:])).as_quat()
    executor = Executor(env, task=None)
    times = np.linspace(0.0, 1.5, 16)
    s = times / times[-1]
    path = np.repeat(start[None], len(times), axis=0)
    path[:, :3] = start[:3] + np.outer(s, goal[:3] - start[:3])
    turn = Rotation.from_quat(goal[3:]) * Rotation.from_quat(start[3:]).inv()
    path[:, 3:] = (
        Rotation.from_rotvec(np.outer(s, turn.as_rotvec())) * Rotation.from_quat(start[3:])
    ).as_quat()
    executor.follow(times, path, OPEN)
    executor.converge(goal, OPEN)
    here = view.gripper()
    assert np.linalg.norm(here[:3] - goal[:3]) < 0.005
    error = Rotation.from_quat(goal[3:]) * Rotation.from_quat(here[3:]).inv()
    assert error.magnitude() < 0.05
    assert executor.steps <= 30 + 30  # the trajectory's 30 control steps and the convergence


def test_an_episode_ends_once_robosuites_success_has_held(suite, monkeypatch):
    from imitrec.robosuite import execute
    from imitrec.robosuite.simulation import make_env

    env = make_env("Lift", "Panda", seed=5)
    env.reset()
    executor = execute.Executor(env, task=None)
    judged = iter([False] * 3 + [True] * 2 + [False] + [True] * 40)
    monkeypatch.setattr(execute, "success", lambda env: next(judged))
    with pytest.raises(execute._Judged):
        executor.hold(executor.view.gripper(), execute.OPEN, 50)
    # success held for HOLD_STEPS consecutive steps, counted afresh after a lapse
    assert executor.steps == 6 + execute.HOLD_STEPS


@pytest.mark.slow
def test_collect_import_run_from_nothing(suite, tmp_path, capsys):
    """The issue's path: collect, import with no map, run; robosuite's demo.hdf5 as its
    script writes it (successful demonstrations that end holding success)."""
    import h5py

    demo = tmp_path / "d.hdf5"
    code, _, err = run(capsys, "robosuite", "collect", "Lift", "--demos", "3", "-o", demo)
    assert code == 0, err
    assert "wrote 3 demonstrations of Lift (Panda" in err
    with h5py.File(demo) as file:
        data = file["data"]
        assert data.attrs["env"] == "Lift" and data.attrs["repository_version"] == "1.5.2"
        assert json.loads(data.attrs["env_info"])["robots"] == "Panda"
        assert sorted(data) == ["demo_1", "demo_2", "demo_3"]
        last_states = [data[name]["states"][-1] for name in data]
    from imitrec.robosuite.simulation import make_env, success

    env = make_env("Lift", "Panda")
    env.reset()
    for state in last_states:  # each ends in success (held for 10 steps)
        env.sim.set_state_from_flattened(state)
        env.sim.forward()
        assert success(env)
    demos = tmp_path / "d.json"
    code, _, err = run(capsys, "import-hdf5", demo, "-o", demos)
    assert code == 0, err
    code, out, err = run(
        capsys, "robosuite", "run", "Lift", demos, "--episodes", "2", "-o", tmp_path / "out"
    )
    assert code == 0, err
    assert "Lift               robust       3" in out
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results[0]["episodes"] == 2 and results[0]["method"] == "robust"
    assert (tmp_path / "out" / "Lift-robust-3-episode0.png").exists()


def test_run_refuses_demonstrations_of_another_task_and_bad_counts(suite, tmp_path, capsys):
    sys.path.insert(0, str(Path(__file__).parent))
    import hdf5factory as hf
    from test_recordings_robosuite_files import NAMES_10, robosuite_file

    rng = np.random.default_rng(1)
    info = {"env_name": "Lift", "robots": "Panda", "control_freq": 20}
    file = robosuite_file(
        tmp_path / "demo.hdf5",
        [hf.demonstration(rng) for _ in range(3)],
        NAMES_10,
        {"env": "Lift", "env_info": json.dumps(info)},
    )
    code, _, err = run(capsys, "robosuite", "run", "Stack", file)
    assert code == 2 and "demonstrations of Lift, not of Stack" in err
    code, _, err = run(capsys, "robosuite", "run", "Lift", file, "--demos", "5")
    assert code == 2 and "5 demonstrations asked for; the file holds 3 (give 2 to 3)" in err


@pytest.mark.slow
def test_the_report_section_collects_imports_runs_and_draws(suite, tmp_path):
    from imitrec.robosuite.report import robosuite_section

    lines, document = robosuite_section(
        tmp_path,
        environments=["Lift"],
        methods=["nearest", "paper"],
        counts=(2,),
        episodes=2,
        baseline_episodes=1,
        jobs=1,
    )
    assert lines[0].startswith("## robosuite")
    assert any(line.startswith("| Lift | `nearest` | 2 | ") for line in lines)
    # the first method's episodes, the others' the first of the same start states
    assert [c["episodes"] for c in document["cells"]] == [2, 1]
    assert document["cpu_seconds"] > document["collect_cpu_seconds"] > 0
    assert (tmp_path / "robosuite" / "robosuite-success.png").exists()
    assert (tmp_path / "robosuite" / "Lift-nearest-2.png").exists()
    assert (tmp_path / "robosuite" / "Lift.hdf5").exists()
