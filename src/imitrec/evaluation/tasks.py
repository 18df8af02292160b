"""Success rates of whole tasks: plans executed step by step on the true state.

For a whole-task scenario (:mod:`imitrec.sim.tasks`), a method and a seed, the
protocol of :mod:`imitrec.evaluation.trials` carries over: one pool of recordings,
``trials`` test cases shared by every method and demo count, trial ``t`` learning
from subset ``t mod S`` of the pool (each subset fitted once, by
:class:`imitrec.task.Task` wrapping the method: ``paper`` and the baselines are
applied step by step, exactly as ``robust``).  Each trial is then executed two ways
on the true state (:meth:`~imitrec.sim.task_scenario.TaskScenario.apply`: the
gripper goes to each step's goal, a held object follows it by its true grasp, a
grasp holds only if the fingers close around the object):

closed loop (the reported number)
    What a robot does: step 1 is planned from the observed start; after each step
    the robot observes the new true state again (the same marker noise, its own
    fingers' opening) and plans from the next step,
    ``task.reproduce(observed, step=k)``.  The trial stops at the first step that
    fails (a robot would not carry on after dropping the cup), so later steps are
    not attempted.
open loop
    The whole plan made once from the start scene, ``task.reproduce(scene)``, its
    goals executed one after the other; the later steps start from the scene the
    task layer *predicted*.

Per step the report gives successes out of the trials that reached the step (so a
step is judged on its own, not on its predecessors' failures); the whole task
succeeds when every step does.  A plan the method cannot make (no candidate
explains the scene) fails at that step, as does a fit that fails (recorded in
``errors``).  With physics, the first ``physics_trials`` trials are also run
closed loop in MuJoCo (:func:`imitrec.physics.run_task`).

Random draws: the pool from ``(seed, 0)``, test case ``t`` from ``(seed, 1, t)``,
subsets from ``(seed, 2, n, j)`` (the single-motion evaluation's streams), the
observation after step ``k`` of trial ``t`` from ``(seed, 3, t, k)``.
"""

from __future__ import annotations

import importlib.util
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from .trials import DEFAULT_SUBSETS, Evaluation, draw_many, subset, subset_indices

TASK_METHODS = ("paper", "robust", "tpgmm", "nearest")
"""The methods the report compares on whole tasks, each applied step by step."""


@dataclass
class TaskTrial:
    """One trial: closed-loop step verdicts (None: not reached), open-loop whole task,
    and the physical closed-loop step verdicts (None where not executed)."""

    closed: list[bool | None]
    open_loop: bool
    physical: list[bool | None] | None = None
    error: str | None = None

    @property
    def whole(self) -> bool:
        return all(v is True for v in self.closed)

    @property
    def physical_whole(self) -> bool | None:
        return None if self.physical is None else all(v is True for v in self.physical)


@dataclass
class TaskCountResult:
    """The trials of one demo count of one whole task and method."""

    demos: int
    steps: list[str]
    trials: list[TaskTrial]
    seconds: float

    def _rate(self, verdicts: list[bool]) -> float:
        return sum(verdicts) / len(verdicts) if verdicts else float("nan")

    @property
    def success_rate(self) -> float:
        """Closed-loop whole-task success."""
        return self._rate([t.whole for t in self.trials])

    @property
    def open_loop_rate(self) -> float:
        return self._rate([t.open_loop for t in self.trials])

    def step_counts(self, physical: bool = False) -> list[tuple[int, int]]:
        """Per step, ``(successes, attempts)`` over the trials that reached it."""
        out = []
        for k in range(len(self.steps)):
            rows = [t.physical if physical else t.closed for t in self.trials]
            verdicts = [r[k] for r in rows if r is not None and r[k] is not None]
            out.append((sum(verdicts), len(verdicts)))
        return out

    @property
    def physical_trials(self) -> int:
        return sum(t.physical is not None for t in self.trials)

    @property
    def physical_rate(self) -> float | None:
        executed = [t.physical_whole for t in self.trials if t.physical is not None]
        return self._rate(executed) if executed else None

    def to_dict(self) -> dict[str, Any]:
        out = {
            "demos": self.demos,
            "trials": len(self.trials),
            "success_rate": self.success_rate,
            "open_loop_success_rate": self.open_loop_rate,
            "steps": [
                {"step": k + 1, "label": label, "successes": s, "attempts": a}
                for k, (label, (s, a)) in enumerate(
                    zip(self.steps, self.step_counts(), strict=True)
                )
            ],
            "seconds": round(self.seconds, 3),
        }
        errors = sorted({t.error for t in self.trials if t.error})
        if errors:
            out["errors"] = errors
        if self.physical_trials:
            out["physical_success_rate"] = self.physical_rate
            out["physical_trials"] = self.physical_trials
            out["physical_steps"] = [
                {"step": k + 1, "successes": s, "attempts": a}
                for k, (s, a) in enumerate(self.step_counts(physical=True))
            ]
        return out


@dataclass
class TaskEvaluation(Evaluation):
    """All demo counts of one whole task and method (:class:`~.trials.Evaluation`'s
    fields, its results per step)."""

    results: list[TaskCountResult] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        results = out.pop("results")
        return {**out, "whole_task": True, "results": results}


def closed_loop(scenario, task, case, observe: Callable[[int], np.random.Generator]):
    """Run ``task`` closed loop on ``case``'s true state: one verdict per step (None after
    the first failure) and the first plan (the open loop's).

    ``observe(k)`` is the generator of the observation made before step ``k`` (1-based,
    from 2).  One case of :func:`closed_loop_many`.
    """
    return closed_loop_many(scenario, task, [case], lambda i, k: observe(k))[0]


def closed_loop_many(
    scenario, task, cases: list, observe: Callable[[int, int], np.random.Generator]
) -> list[tuple[list[bool | None], Any]]:
    """:func:`closed_loop` for many cases at once: step ``k`` is planned for every case
    still going by one ``task.reproduce_many(scenes, step=k)``.

    ``observe(i, k)`` is the generator of case ``i``'s observation before step ``k``.
    Returns ``(verdicts, first plan)`` per case, as :func:`closed_loop`.
    """
    steps = len(scenario.steps)
    verdicts: list[list[bool | None]] = [[None] * steps for _ in cases]
    first: list = [None] * len(cases)
    states = [case.truth for case in cases]
    scenes = [case.scene for case in cases]
    going = list(range(len(cases)))
    for k in range(1, steps + 1):
        if not going:
            break
        plans = task.reproduce_many([scenes[i] for i in going], step=k, errors="return")
        still = []
        for i, plan in zip(going, plans, strict=True):
            if isinstance(plan, InputError):
                verdicts[i][k - 1] = False
                continue
            first[i] = plan if first[i] is None else first[i]
            step = plan.steps[0]
            after = scenario.apply(states[i], step.decision.goal[_gripper(step)], step.grip)
            verdicts[i][k - 1] = bool(scenario.step_success(k - 1, states[i], after))
            if not verdicts[i][k - 1]:
                continue
            states[i] = after
            if k < steps:  # the robot looks again before the next step
                scenes[i] = scenario.perceive(after, observe(i, k + 1))
            still.append(i)
        going = still
    return list(zip(verdicts, first, strict=True))


def open_loop(scenario, case, plan) -> bool:
    """Whether the whole ``plan`` (made once from the start) achieves the task."""
    if plan is None or len(plan.steps) != len(scenario.steps):
        return False
    goals = [(s.decision.goal[_gripper(s)], s.grip) for s in plan.steps]
    return all(o.success for o in scenario.run(case, goals))


def _gripper(step) -> str:
    from ..sim.scenario import GRIPPER

    return step.decision.binding.get("gripper", GRIPPER)


def make_task(method: str, params: dict[str, Any]):
    """A :class:`imitrec.task.Task` of ``method`` (any registered method name)."""
    from ..task import Task

    return Task(method, **params)


def run_task_chunk(
    scenario_name: str,
    method: str,
    params: dict[str, Any],
    pool,
    indices: np.ndarray,
    cases: list,
    numbers: list[int],
    seed: int,
    physics: list[bool],
) -> list[TaskTrial]:
    """Fit once on ``pool[indices]`` and run every case (trial numbers ``numbers``), closed
    loop all at once (:func:`closed_loop_many`)."""
    from ..sim import get_scenario

    scenario = get_scenario(scenario_name)
    try:
        task = make_task(method, params).fit(subset(pool, indices))
    except InputError as error:
        steps = len(scenario.steps)
        return [TaskTrial([False] + [None] * (steps - 1), False, error=str(error)) for _ in cases]
    looped = closed_loop_many(
        scenario, task, cases, lambda i, k: np.random.default_rng([seed, 3, numbers[i], k])
    )
    out = []
    for case, t, execute, (verdicts, plan) in zip(cases, numbers, physics, looped, strict=True):
        trial = TaskTrial(verdicts, open_loop(scenario, case, plan))
        if execute:
            from ..physics import run_task

            trial.physical = run_task(
                scenario, case, task, lambda k, t=t: np.random.default_rng([seed, 4, t, k])
            ).verdicts
        out.append(trial)
    return out


def packed_task_chunk(pool: bytes, cases: bytes, *args) -> list[TaskTrial]:
    """:func:`run_task_chunk` with its pool and its cases pickled (``pool``, ``cases``:
    :func:`pickle.dumps` of them) and its other arguments (``args``) as they are: a worker
    gets two byte strings instead of every array through joblib's per-array reducer."""
    name, method, params, indices, numbers, seed, physics = args
    return run_task_chunk(
        name, method, params, pickle.loads(pool), indices, pickle.loads(cases),
        numbers, seed, physics,
    )  # fmt: skip


def _shipped(args: tuple, packed: dict) -> tuple:
    """The arguments of :func:`packed_task_chunk` for :func:`run_task_chunk`'s ``args``; the
    pool pickled once per scenario and the cases once per subset (kept in ``packed``)."""
    name, method, params, pool, indices, cases, numbers, seed, physics = args
    if (name, None) not in packed:
        packed[name, None] = pickle.dumps(pool, protocol=pickle.HIGHEST_PROTOCOL)
    if (name, numbers[0]) not in packed:
        packed[name, numbers[0]] = pickle.dumps(cases, protocol=pickle.HIGHEST_PROTOCOL)
    shipped = (name, method, params, indices, numbers, seed, physics)
    return packed[name, None], packed[name, numbers[0]], *shipped


@dataclass
class TaskSpec:
    """One whole-task evaluation: a scenario, a method and its parameters."""

    scenario: str
    method: str
    params: dict[str, Any] = field(default_factory=dict)
    demo_counts: list[int] | None = None
    physics_trials: int = 0


def evaluate_tasks(
    specs: list[TaskSpec],
    trials: int = 100,
    seed: int = 0,
    subsets: int = DEFAULT_SUBSETS,
    n_jobs: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list[TaskEvaluation]:
    """Run whole-task evaluations (see the module docstring) in one pool of workers."""
    from ..sim import get_scenario

    if trials < 1:
        raise InputError("--trials", "", f"must be at least 1, got {trials}")
    if any(s.physics_trials for s in specs) and importlib.util.find_spec("mujoco") is None:
        raise InputError("--physics", "", "needs MuJoCo: pip install 'imitrec[sim]'")
    n_subsets = min(subsets, trials)
    names = list(dict.fromkeys(spec.scenario for spec in specs))
    drawn = draw_many([get_scenario(name) for name in names], trials, seed, n_jobs)
    jobs = []
    for s, spec in enumerate(specs):
        scenario = get_scenario(spec.scenario)
        counts = list(spec.demo_counts or scenario.demo_counts)
        for n in counts:
            if not 2 <= n <= scenario.pool_size:
                raise InputError(
                    "--demos", "", f"{n} demonstrations: {spec.scenario} has 2 to "
                    f"{scenario.pool_size}",
                )  # fmt: skip
        spec.demo_counts = counts
        pool, cases = drawn[spec.scenario]
        for n in counts:
            for j in range(n_subsets):
                chosen = list(range(j, trials, n_subsets))
                indices = subset_indices(seed, scenario.pool_size, n, j)
                flags = [t < spec.physics_trials for t in chosen]
                args = (spec.scenario, spec.method, spec.params, pool, indices,
                        [cases[t] for t in chosen], chosen, seed, flags)  # fmt: skip
                jobs.append((s, n, args))
    started = time.perf_counter()
    outputs: list = []
    if n_jobs == 1:
        for job in jobs:
            outputs.append(run_task_chunk(*job[2]))
            if progress:
                progress(len(job[2][5]))
    else:
        from joblib import delayed

        from ..workers import parallel

        runner = parallel(n_jobs)
        packed: dict = {}
        tasks = (delayed(packed_task_chunk)(*_shipped(job[2], packed)) for job in jobs)
        for job, result in zip(jobs, runner(tasks), strict=True):
            outputs.append(result)
            if progress:
                progress(len(job[2][5]))
    elapsed = time.perf_counter() - started
    total = sum(len(out) for out in outputs)
    evaluations = []
    for s, spec in enumerate(specs):
        scenario = get_scenario(spec.scenario)
        labels = [step.label for step in scenario.steps]
        evaluation = TaskEvaluation(spec.scenario, spec.method, seed, dict(spec.params))
        for n in spec.demo_counts:
            rows = [
                r for job, out in zip(jobs, outputs, strict=True) if job[:2] == (s, n) for r in out
            ]
            evaluation.results.append(
                TaskCountResult(n, labels, rows, elapsed * len(rows) / max(1, total))
            )
        evaluations.append(evaluation)
    return evaluations
