"""Whole-task evaluation: closed and open loop on the true state, and through the CLI."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from imitrec.cli import main
from imitrec.encoding import plan_document
from imitrec.evaluation.tasks import (
    TaskSpec,
    closed_loop,
    closed_loop_many,
    evaluate_tasks,
    make_task,
    open_loop,
)
from imitrec.evaluation.trials import draw, subset, subset_indices
from imitrec.sim import TASK_SCENARIOS
from imitrec.sim.scenario import GRIPPER


class RuleTask:
    """A stand-in for a fitted Task that plans the scenario's rule from the *true* state
    (shifted by ``error`` at step ``wrong``) -- the protocol, not a method, is under test."""

    def __init__(self, scenario, case, wrong=None, error=(0.0, 0.0, 0.0)):
        self.scenario, self.case, self.wrong, self.error = scenario, case, wrong, error
        self.seen = []

    def reproduce(self, scene, step=1):
        self.seen.append((step, scene))
        goals = self.scenario.teacher_goals(self.case)
        steps = []
        for k, (pose, grip) in enumerate(goals[step - 1 :], start=step):
            pose = pose.copy()
            if k == self.wrong:
                pose[:3] += self.error
            decision = SimpleNamespace(goal={GRIPPER: pose}, binding={"gripper": GRIPPER})
            steps.append(SimpleNamespace(decision=decision, grip=grip))
        return SimpleNamespace(steps=steps)

    def reproduce_many(self, scenes, step=1, errors="raise"):
        return [self.reproduce(scene, step) for scene in scenes]


def _observer(k):
    return np.random.default_rng(k)


def test_closed_loop_replans_from_each_observed_step():
    scenario = TASK_SCENARIOS["task_stack_blocks"]
    case = scenario.test_case(np.random.default_rng(0))
    task = RuleTask(scenario, case)
    verdicts, first = closed_loop(scenario, task, case, _observer)
    assert verdicts == [True] * len(scenario.steps)
    assert [k for k, _ in task.seen] == list(range(1, len(scenario.steps) + 1))
    # the scene of step 3 shows green where step 2 put it, observed with noise
    green = task.seen[2][1].poses["green_block"]
    blue = case.truth.poses["blue_block"]
    assert np.hypot(*(green[:2] - blue[:2])) < 0.02 and green[2] > blue[2] + 0.03
    assert open_loop(scenario, case, first)


def test_closed_loop_stops_at_the_first_failed_step():
    scenario = TASK_SCENARIOS["task_pick_place"]
    case = scenario.test_case(np.random.default_rng(1))
    task = RuleTask(scenario, case, wrong=2, error=(0.08, 0.0, 0.0))
    verdicts, first = closed_loop(scenario, task, case, _observer)
    assert verdicts == [True, False, None]
    assert not open_loop(scenario, case, first)


def test_closed_loop_many_is_closed_loop_case_by_case():
    """Planning every case's step k in one reproduce_many changes no verdict nor plan."""
    scenario = TASK_SCENARIOS["task_pick_place"]
    pool, cases = draw(scenario, 6, 0)
    task = make_task("paper", {}).fit(subset(pool, subset_indices(0, scenario.pool_size, 5, 0)))

    def observe(t, k):
        return np.random.default_rng([0, 3, t, k])

    together = closed_loop_many(scenario, task, cases, observe)
    for t, case in enumerate(cases):
        verdicts, plan = closed_loop(scenario, task, case, lambda k, t=t: observe(t, k))
        assert together[t][0] == verdicts
        if plan is None:
            assert together[t][1] is None
        else:
            assert plan_document(together[t][1]) == plan_document(plan)
    assert any(v[0] for v, _ in together)  # the task is not failed from the start


def test_evaluate_tasks_counts_steps_over_the_trials_that_reached_them():
    (evaluation,) = evaluate_tasks(
        [TaskSpec("task_hand_over", "nearest", demo_counts=[5])], trials=4, subsets=2
    )
    result = evaluation.results[0]
    assert len(result.trials) == 4
    (s1, a1), (s2, a2) = result.step_counts()
    assert a1 == 4 and a2 == s1
    assert result.success_rate == sum(t.whole for t in result.trials) / 4
    document = result.to_dict()
    assert document["steps"][0]["label"] == "grasp the cup"


def test_evaluate_command_on_a_whole_task(capsys):
    code = main(
        ["evaluate", "task_hand_over", "--method", "paper", "--demos", "5", "--trials", "3",
         "--subsets", "1", "-j", "1", "--json"]
    )  # fmt: skip
    assert code == 0
    document = json.loads(capsys.readouterr().out)
    assert document["whole_task"] and document["method"] == "paper"
    (result,) = document["results"]
    assert result["trials"] == 3 and len(result["steps"]) == 2
    assert 0.0 <= result["success_rate"] <= 1.0


def test_evaluate_command_refuses_the_oracle_on_a_whole_task(capsys):
    assert main(["evaluate", "task_pick_place", "--method", "oracle", "--trials", "1"]) == 2
    assert "whole task" in capsys.readouterr().err


def test_paper_command_writes_the_whole_task_section(tmp_path):
    out = tmp_path / "report"
    code = main(
        ["paper", "-o", str(out), "--scenarios", "task_hand_over", "--methods", "nearest",
         "--task-trials", "2", "-j", "1"]
    )  # fmt: skip
    assert code == 0
    report = (out / "report.md").read_text()
    assert "## Whole tasks" in report and "### task_hand_over" in report
    assert "| nearest | 5 |" in report and "| nearest | 10 |" in report
    assert (out / "task_task_hand_over.png").stat().st_size > 0
    document = json.loads((out / "results.json").read_text())
    assert [t["scenario"] for t in document["tasks"]] == ["task_hand_over"]
    assert document["evaluations"] == []  # no single-motion scenario asked for


@pytest.mark.slow  # make test pictures a plan in MuJoCo in test_physics_task, the report without it
def test_with_physics_the_report_pictures_a_whole_plan_in_mujoco(tmp_path):
    from imitrec.physics._backend import configure_gl

    configure_gl()  # the offscreen OpenGL backend, if MuJoCo is not imported yet
    pytest.importorskip("mujoco")
    out = tmp_path / "report"
    code = main(
        ["paper", "-o", str(out), "--scenarios", "task_hand_over", "--methods", "robust",
         "--task-trials", "1", "--physics", "--task-physics-trials", "1", "-j", "1"]
    )  # fmt: skip
    assert code == 0
    report = (out / "report.md").read_text()
    assert "![task_hand_over in MuJoCo: every step settled](task_task_hand_over_physics.png)" in (
        report
    )
    assert "steps executed)" in report
    data = (out / "task_task_hand_over_physics.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000


def test_workers_get_the_pool_and_cases_packed_and_decide_the_same():
    """evaluate_tasks on two workers (pool and cases sent as pickles, packed_task_chunk)
    gives the trials of one process (run_task_chunk on the objects)."""
    specs = [TaskSpec("task_hand_over", m, demo_counts=[5]) for m in ("nearest", "paper")]
    one = evaluate_tasks(specs, trials=4, subsets=2, n_jobs=1)
    two = evaluate_tasks(specs, trials=4, subsets=2, n_jobs=2)
    for a, b in zip(one, two, strict=True):
        assert [t.closed for t in a.results[0].trials] == [t.closed for t in b.results[0].trials]
        assert [t.open_loop for t in a.results[0].trials] == [
            t.open_loop for t in b.results[0].trials
        ]


def test_evaluate_with_recordings_that_stop_early(capsys):
    from imitrec.cli import main

    argv = ["evaluate", "task_pick_place", "--stop-early", "0.4", "--trials", "4", "--demos", "5"]
    assert main([*argv, "--subsets", "2", "--jobs", "1", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["scenario"] == "task_pick_place@stop-early=0.4"
    assert document["results"][0]["trials"] == 4
    assert main(["evaluate", "place_on_coaster", "--stop-early", "0.4", "--trials", "2"]) == 2
    assert "--stop-early: place_on_coaster is not a whole task" in capsys.readouterr().err
