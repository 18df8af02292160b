"""Success rates over simulated reproductions: the protocol of the paper's section V.

For a scenario, a method and a seed:

* one pool of demonstrations is drawn (``scenario.demonstration_pool``);
* ``trials`` test cases are drawn, the same for every demo count and method
  (so that methods are compared on identical start states);
* for each demo count ``n``, trial ``t`` learns from subset ``t mod S`` of the
  pool, where the ``S`` subsets (``subsets``, default 10) are random ``n``-subsets
  of the pool, each fitted once;
* a trial succeeds if the scenario's success rule accepts the decision's goal on
  the true state; a method that cannot decide (no candidate explains the scene)
  fails that trial, recorded as the template ``(none)``.

Every random draw comes from a generator seeded by ``(seed, purpose, ...)``, so a
result depends on the seed only -- not on the number of worker processes.
"""

from __future__ import annotations

import importlib.util
import pickle
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..scene import DemonstrationSet

NO_DECISION = "(none)"
DEFAULT_SUBSETS = 10


@dataclass
class CountResult:
    """The trials of one demo count."""

    demos: int
    trials: int
    successes: int
    templates: dict[str, int]
    #: Measured: time spent fitting and deciding these trials, summed over workers.
    seconds: float
    physical_successes: int | None = None
    physical_trials: int = 0
    #: Template -> its free roles' binding (``"X=coaster"``) -> how often chosen so.
    bindings: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    def to_dict(self) -> dict[str, Any]:
        out = {
            "demos": self.demos,
            "trials": self.trials,
            "success_rate": self.success_rate,
            "templates": dict(self.templates),
            "seconds": round(self.seconds, 3),
        }
        if self.bindings:
            out["bindings"] = {k: dict(v) for k, v in self.bindings.items()}
        if self.physical_successes is not None:
            out["physical_success_rate"] = self.physical_successes / self.physical_trials
            out["physical_trials"] = self.physical_trials
        return out


@dataclass
class Evaluation:
    """All demo counts of one scenario and method."""

    scenario: str
    method: str
    seed: int
    params: dict[str, Any]
    results: list[CountResult] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "method": self.method,
            "seed": self.seed,
            "params": dict(self.params),
            "results": [r.to_dict() for r in self.results],
        }


def subset(pool: DemonstrationSet, indices) -> DemonstrationSet:
    """The demonstrations of ``pool`` at ``indices`` (in pool order)."""
    chosen = [pool.demonstrations[i] for i in sorted(indices)]
    return DemonstrationSet(pool.action, pool.frame, pool.entities, chosen, pool.source)


def subset_indices(seed: int, pool_size: int, n: int, j: int) -> np.ndarray:
    """The ``j``-th random ``n``-subset of a pool, determined by the seed alone."""
    rng = np.random.default_rng([seed, 2, n, j])
    return np.sort(rng.choice(pool_size, size=n, replace=False))


def make_estimator(method: str, scenario, params: dict[str, Any]):
    """The estimator of ``method`` (``oracle`` gets the scenario's true candidate)."""
    from ..methods import make_method, params_for

    if method == "oracle":
        from ..baselines.oracle import Oracle

        template, binding = scenario.oracle
        return Oracle(template, binding, **_oracle_params(params))
    return make_method(method, **params_for(method, params))


#: The parameters an oracle takes (of those given for the evaluation).
ORACLE_PARAMS = ("alpha", "bin_length", "bin_angle", "library")


def _oracle_params(params: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in params.items() if k in ORACLE_PARAMS}


def _plain(params: dict[str, Any]) -> tuple | None:
    """``params`` as a sorted tuple, or None if a value is not a plain number or string."""
    if not all(isinstance(v, int | float | str | bool | None) for v in params.values()):
        return None
    return tuple(sorted(params.items()))


def run_chunk(
    scenario_name: str,
    method: str,
    params: dict[str, Any],
    pool: DemonstrationSet,
    indices: np.ndarray,
    cases: list,
    physics: bool | list[bool] = False,
    fitted=None,
    demos: DemonstrationSet | None = None,
) -> list[tuple[bool, str, bool | None, str]]:
    """Fit once on ``pool[indices]``, decide every case at once (``reproduce_many``) and
    judge every goal at once (``success_many``): ``(success, template, physical,
    binding)`` per case.

    ``physics`` (one flag, or one per case) says which cases are also executed in
    MuJoCo; ``physical`` is ``None`` for the others.  ``binding`` names the objects
    the template's free roles were bound to (``"X=coaster"``; empty if none).
    ``fitted``, if given, is the estimator already fitted on ``pool[indices]``; ``demos``,
    if given, is ``pool[indices]`` already taken (:func:`subset`).  A method
    that cannot be fitted on the subset (an :class:`~imitrec.errors.InputError`: the
    oracle's true candidate does not exist in it, no expert recommends a template)
    decides none of its cases: each is ``(False, "(none)", ...)``.
    """
    from ..sim import get_scenario

    scenario = get_scenario(scenario_name)
    flags = physics if isinstance(physics, list) else [physics] * len(cases)
    estimator = fitted
    if estimator is None:
        try:
            if demos is None:
                demos = subset(pool, indices)
            estimator = make_estimator(method, scenario, params).fit(demos)
        except InputError:  # the method cannot learn from this subset: it decides nothing
            return [(False, NO_DECISION, False if execute else None, "") for execute in flags]
    decisions = estimator.reproduce_many([case.scene for case in cases], errors="return")
    decided = [i for i, d in enumerate(decisions) if not isinstance(d, InputError)]
    judged = scenario.success_many(
        [cases[i] for i in decided], [decisions[i].goal for i in decided]
    )
    success = dict(zip(decided, judged.tolist(), strict=True))
    out = []
    for i, (case, decision, execute) in enumerate(zip(cases, decisions, flags, strict=True)):
        if isinstance(decision, InputError):
            out.append((False, NO_DECISION, False if execute else None, ""))
            continue
        ok = success[i]
        physical = None
        if execute:
            from ..physics import physical_success

            physical = bool(physical_success(scenario, case, decision))
        free = ", ".join(
            f"{k}={v}" for k, v in decision.binding.items() if k not in ("gripper", "held")
        )
        out.append((ok, decision.template, physical, free))
    return out


def timed_chunk(*args) -> tuple[float, list[tuple[bool, str, bool | None, str]]]:
    """:func:`run_chunk` and the seconds it took in its worker (fit and decisions)."""
    started = time.perf_counter()
    rows = run_chunk(*args)
    return time.perf_counter() - started, rows


def timed_chunks(chunks: list[tuple]) -> list[tuple[float, list]]:
    """:func:`timed_chunk` of several chunks of one subset's trials, in one worker.

    The chunks share the subset: its demonstrations are taken from the pool once.  An
    ``oracle`` chunk with a ``robust`` one of the same parameters (those an oracle
    takes) is not fitted again: its estimator is derived from robust's
    (:meth:`~imitrec.baselines.oracle.Oracle.from_fitted`, the same decisions as
    fitting it), so the seconds of robust's chunk hold the shared fit.  The baselines
    detect the subset's held objects once (:func:`~imitrec.baselines.common.one_detection`).
    """
    from ..baselines.common import one_detection
    from ..method.stages.preprocessing import shared_preprocessing

    robust_params = {
        _plain(args[2]) for args in chunks if args[1] == "robust" and _plain(args[2]) is not None
    }
    shared = {
        key
        for args in chunks
        if args[1] == "oracle" and (key := _plain(_oracle_params(args[2]))) in robust_params
    }
    demos: dict[tuple, DemonstrationSet] = {}  # the subset's demonstrations, taken once
    robust: dict[tuple, Any] = {}  # robust fitted on the subset, by parameters
    out = []
    with one_detection(), shared_preprocessing():
        for args in chunks:
            out.append(_timed_chunk(args, demos, robust, shared))
    return out


def _timed_chunk(args: tuple, demos: dict, robust: dict, shared: set) -> tuple[float, list]:
    """One chunk of :func:`timed_chunks` (``demos``, ``robust``: what the chunks before took
    and fitted; ``shared``: robust's parameters an oracle chunk shares)."""
    from ..sim import get_scenario

    started = time.perf_counter()
    scenario_name, method, params, pool, indices = args[:5]
    taken = tuple(indices.tolist())
    if taken not in demos:
        demos[taken] = subset(pool, indices)
    fitted = None
    try:
        if method == "robust" and _plain(params) in shared:
            scenario = get_scenario(scenario_name)
            fitted = make_estimator(method, scenario, params).fit(demos[taken])
            robust[taken, _plain(params)] = fitted
        elif method == "oracle" and (taken, _plain(_oracle_params(params))) in robust:
            from ..baselines.oracle import Oracle

            base = robust[taken, _plain(_oracle_params(params))]
            fitted = Oracle.from_fitted(base, *get_scenario(scenario_name).oracle)
    except InputError:  # run_chunk finds it again: no decisions
        fitted = None
    rows = run_chunk(*args, fitted=fitted, demos=demos[taken])
    return time.perf_counter() - started, rows


def packed_chunks(pool: bytes, cases: bytes, chunks: list[tuple]) -> list[tuple[float, list]]:
    """:func:`timed_chunks` of chunks whose pool and test cases come pickled (``pool``,
    ``cases``: :func:`pickle.dumps` of the pool and of the subset's cases), each chunk
    ``(scenario, method, params, indices, flags)``.

    A worker gets the pool and the cases once per subset as two byte strings, which
    are sent as they are, instead of every array of every chunk through joblib's
    per-array reducer (most of the parent's time before).
    """
    pool_, cases_ = pickle.loads(pool), pickle.loads(cases)
    return timed_chunks(
        [(name, method, params, pool_, indices, cases_, flags)
         for name, method, params, indices, flags in chunks]
    )  # fmt: skip


def subset_tasks(jobs: list[tuple], todo: list[int]) -> list[list[int]]:
    """The jobs ``todo`` (indices into ``jobs``, each ``(spec, n, chunk, j)``) as tasks for
    :func:`timed_chunks`, in order of their first job: every job of one scenario, demo
    count and subset ``j`` (every method, every parameter) in one task, so that they
    share the subset's demonstrations, its test cases and robust's fit with the
    oracle."""
    tasks: list[list[int]] = []
    where: dict[tuple, int] = {}
    for k in todo:
        _, n, chunk, j = jobs[k]
        key = (chunk[0], n, j)
        if key not in where:
            where[key] = len(tasks)
            tasks.append([])
        tasks[where[key]].append(k)
    return tasks


@dataclass
class Spec:
    """One evaluation to run: a scenario, a method and its parameters."""

    scenario: str
    method: str
    params: dict[str, Any] = field(default_factory=dict)
    demo_counts: list[int] | None = None
    #: Execute in MuJoCo only the first ``physics_trials`` trials (None: as ``physics``
    #: of :func:`evaluate_many` says, every trial or none) ...
    physics_trials: int | None = None
    #: ... of these demo counts (None: every count).
    physics_counts: list[int] | None = None


#: Test cases a worker draws per job in :func:`draw_many`.
DRAW_CHUNK = 25

#: ``(scenario name, seed) -> (scenario, pool, cases)``: what :func:`draw_many` drew in
#: this process, so that the report's sections (section V, the ablation, the whole
#: tasks) draw each scenario's pool and test cases once.
_DRAWN: dict[tuple[str, int], tuple[Any, DemonstrationSet, list]] = {}


def draw(scenario, trials: int, seed: int):
    """The seed's pool of demonstrations and its ``trials`` test cases (see
    :func:`draw_many`)."""
    return draw_many([scenario], trials, seed)[scenario.name]


def _draw_pool(scenario, seed: int) -> DemonstrationSet:
    return scenario.demonstration_pool(np.random.default_rng([seed, 0]))


def _draw_cases(scenario, seed: int, start: int, stop: int) -> list:
    return [scenario.test_case(np.random.default_rng([seed, 1, t])) for t in range(start, stop)]


def draw_many(scenarios: list, trials: int, seed: int, n_jobs: int = 1) -> dict[str, tuple]:
    """Every scenario's pool and its first ``trials`` test cases: ``{name: (pool, cases)}``.

    The pool comes from the generator seeded ``(seed, 0)``, test case ``t`` from its own
    generator ``(seed, 1, t)``; so the cases can be drawn in any order, in chunks of
    :data:`DRAW_CHUNK` on ``n_jobs`` worker processes, and the first ``trials`` of a
    longer draw are those of a shorter one.  What was drawn is kept for the process
    (:data:`_DRAWN`, per scenario object and seed) and only what is missing is drawn.
    """
    work: list[tuple[str, Callable, tuple]] = []
    for scenario in {s.name: s for s in scenarios}.values():
        cached = _DRAWN.get((scenario.name, seed))
        if cached is None or cached[0] is not scenario:
            work.append((scenario.name, _draw_pool, (scenario, seed)))
            have = 0
            _DRAWN.pop((scenario.name, seed), None)
        else:
            have = len(cached[2])
        for start in range(have, trials, DRAW_CHUNK):
            stop = min(start + DRAW_CHUNK, trials)
            work.append((scenario.name, _draw_cases, (scenario, seed, start, stop)))
    if n_jobs == 1 or len(work) < 2:
        results = [function(*args) for _, function, args in work]
    else:
        from joblib import delayed

        from ..workers import parallel

        results = list(parallel(n_jobs)(delayed(function)(*args) for _, function, args in work))
    by_name = {s.name: s for s in scenarios}
    for (name, function, _), result in zip(work, results, strict=True):
        if function is _draw_pool:
            _DRAWN[(name, seed)] = (by_name[name], result, [])
        else:
            _DRAWN[(name, seed)][2].extend(result)  # chunks come back in order
    out = {}
    for name in by_name:
        _, pool, cases = _DRAWN[(name, seed)]
        out[name] = (pool, cases[:trials])
    return out


def _job_key(args: tuple, j: int, seed: int, subsets: int) -> tuple | None:
    """What decides a job's rows: its scenario, method, parameters and subset ``j`` (its
    demonstrations and its trials ``j, j + subsets, ...``, the same cases whatever the
    number of trials); None if a parameter is not a plain value (a library)."""
    scenario, method, params, _, indices, _, _ = args
    plain = _plain(params)
    if plain is None:
        return None
    return (scenario, method, plain, tuple(indices.tolist()), j, seed, subsets)


def _decided(decided: dict, key: tuple | None, flags: list[bool]) -> tuple[float, list] | None:
    """A job's ``(seconds, rows)`` from ``decided``: the first ``len(flags)`` rows of a job
    of as many trials or more (a longer section's), if those were run with the same cases
    executed in MuJoCo, or with some where this one executes none; the seconds in
    proportion."""
    if key is None or key not in decided:
        return None
    ran, (seconds, rows) = decided[key]
    if len(ran) < len(flags):
        return None
    if len(ran) > len(flags):
        seconds *= len(flags) / len(ran)
        ran, rows = ran[: len(flags)], rows[: len(flags)]
    if ran == flags:
        return seconds, rows
    if not any(flags):
        return seconds, [(ok, template, None, free) for ok, template, _, free in rows]
    return None


def _shipped(jobs: list[tuple], task: list[int], drawn: dict, packed: dict) -> tuple:
    """The arguments of :func:`packed_chunks` for ``task``: its scenario's pool and its
    subset's test cases (those of its chunks) pickled, once per scenario and subset
    (kept in ``packed``), and its chunks."""
    _, _, first, j = jobs[task[0]]
    name = first[0]
    if (name, None) not in packed:
        packed[name, None] = pickle.dumps(drawn[name][0], protocol=pickle.HIGHEST_PROTOCOL)
    if (name, j) not in packed:
        packed[name, j] = pickle.dumps(first[5], protocol=pickle.HIGHEST_PROTOCOL)
    chunks = [(c[0], c[1], c[2], c[4], c[6]) for c in (jobs[k][2] for k in task)]
    return packed[name, None], packed[name, j], chunks


def evaluate_many(
    specs: list[Spec],
    trials: int = 500,
    seed: int = 0,
    subsets: int = DEFAULT_SUBSETS,
    n_jobs: int = 1,
    physics: bool = False,
    progress: Callable[[int], None] | None = None,
    finished: Callable[[str], None] | None = None,
    decided: dict | None = None,
    evaluated: Callable[[list[Evaluation]], None] | None = None,
) -> list[Evaluation]:
    """Run several evaluations in one pool of workers (see :func:`evaluate`).

    ``finished(scenario)`` is called once every trial of a scenario is done (all its
    specs), then ``evaluated`` with the scenario's evaluations (in the order of
    ``specs``), while the workers go on with the next; jobs run scenario after scenario
    in the order of ``specs``.  ``decided``, a
    dict shared by several calls (the report's sections), keeps every job's rows: a job
    that an earlier call ran (the same scenario, method, parameters and subset, on as
    many trials or more) is not run again -- the ablation's ``robust`` is section V's.
    """
    from ..sim import get_scenario

    if trials < 1:
        raise InputError("--trials", "", f"must be at least 1, got {trials}")
    wants_physics = physics or any(spec.physics_trials for spec in specs)
    if wants_physics and importlib.util.find_spec("mujoco") is None:
        raise InputError("--physics", "", "needs MuJoCo: pip install 'imitrec[sim]'")
    n_subsets = min(subsets, trials)
    names = list(dict.fromkeys(spec.scenario for spec in specs))
    drawn = draw_many([get_scenario(name) for name in names], trials, seed, n_jobs)
    jobs = [
        job
        for s, spec in enumerate(specs)
        for job in _spec_jobs(s, spec, drawn[spec.scenario], trials, seed, n_subsets, physics)
    ]

    # scenario by scenario; in each, subset by subset (the order the tasks run in)
    jobs.sort(key=lambda job: (names.index(specs[job[0]].scenario), job[1], job[3]))
    left = Counter(specs[job[0]].scenario for job in jobs)
    keys = [_job_key(job[2], job[3], seed, n_subsets) for job in jobs]
    decided = {} if decided is None else decided
    known = {k: _decided(decided, key, jobs[k][2][6]) for k, key in enumerate(keys)}
    todo = [k for k, rows in known.items() if rows is None]
    tasks = subset_tasks(jobs, todo)
    timed: list = [known[k] for k in range(len(jobs))]  # (seconds, rows) per job
    if n_jobs == 1:
        results = (timed_chunks([jobs[k][2] for k in task]) for task in tasks)
    else:
        from joblib import delayed

        from ..workers import parallel

        packed: dict = {}
        results = parallel(n_jobs)(
            delayed(packed_chunks)(*_shipped(jobs, task, drawn, packed)) for task in tasks
        )
    by_count: dict[tuple[int, int], list[int]] = {}
    for k, job in enumerate(jobs):
        by_count.setdefault(job[:2], []).append(k)
    evaluations: list[Evaluation | None] = [None] * len(specs)
    done = iter(zip(tasks, results, strict=True))
    for k, job in enumerate(jobs):
        while timed[k] is None:  # a task's first job comes first: it holds k or one before
            task, result = next(done)
            for member, member_result in zip(task, result, strict=True):
                timed[member] = member_result
                if keys[member] is not None:
                    decided[keys[member]] = (jobs[member][2][6], member_result)
        if progress:
            progress(len(job[2][5]))
        name = specs[job[0]].scenario
        left[name] -= 1
        if not left[name]:  # every job of the scenario is done: its evaluations
            mine = [s for s, spec in enumerate(specs) if spec.scenario == name]
            for s in mine:
                evaluations[s] = _evaluation(specs[s], s, seed, by_count, timed)
            if finished:
                finished(name)
            if evaluated:
                evaluated([evaluations[s] for s in mine])
    for s, spec in enumerate(specs):  # a spec without jobs (no demo count)
        if evaluations[s] is None:
            evaluations[s] = _evaluation(spec, s, seed, by_count, timed)
    return evaluations


def _spec_jobs(s: int, spec: Spec, drawn, trials: int, seed: int, n_subsets: int, physics: bool):
    """The jobs of ``spec`` (the ``s``-th; ``drawn``: its scenario's pool and test cases):
    one per demo count and subset, ``(s, n, chunk, j)``.  Sets ``spec.demo_counts`` (the
    scenario's where it gives none) after checking them."""
    from ..sim import get_scenario

    scenario = get_scenario(spec.scenario)
    counts = list(spec.demo_counts or scenario.demo_counts)
    for n in counts:
        if not 2 <= n <= scenario.pool_size:
            raise InputError(
                "--demos",
                "",
                f"{n} demonstrations: {spec.scenario} has 2 to {scenario.pool_size}",
            )
    spec.demo_counts = counts
    pool, cases = drawn
    limit = spec.physics_trials if spec.physics_trials is not None else (trials if physics else 0)
    jobs = []
    for n in counts:
        executed = spec.physics_counts is None or n in spec.physics_counts
        for j in range(n_subsets):
            chosen = list(range(j, trials, n_subsets))
            members = [cases[t] for t in chosen]
            flags = [executed and t < limit for t in chosen]
            indices = subset_indices(seed, scenario.pool_size, n, j)
            chunk = (spec.scenario, spec.method, spec.params, pool, indices, members, flags)
            jobs.append((s, n, chunk, j))
    return jobs


def _evaluation(spec: Spec, s: int, seed: int, by_count: dict, timed: list) -> Evaluation:
    """The evaluation of ``spec`` (the ``s``-th) from its jobs' ``(seconds, rows)``
    (``timed``; ``by_count``: ``(s, n)`` -> the jobs' indices)."""
    evaluation = Evaluation(spec.scenario, spec.method, seed, _public(spec.params))
    for n in spec.demo_counts:
        mine = by_count.get((s, n), [])
        rows = [r for k in mine for r in timed[k][1]]
        templates = Counter(row[1] for row in rows)
        executed = [row[2] for row in rows if row[2] is not None]
        bindings: dict[str, Counter] = {}
        for row in rows:
            if row[3]:
                bindings.setdefault(row[1], Counter())[row[3]] += 1
        evaluation.results.append(
            CountResult(
                demos=n,
                trials=len(rows),
                successes=sum(row[0] for row in rows),
                templates=dict(sorted(templates.items(), key=lambda kv: (-kv[1], kv[0]))),
                seconds=sum(timed[k][0] for k in mine),
                physical_successes=sum(executed) if executed else None,
                physical_trials=len(executed),
                bindings={k: dict(v.most_common()) for k, v in sorted(bindings.items())},
            )
        )
    return evaluation


def evaluate(
    scenario_name: str,
    method: str,
    demo_counts: list[int] | None = None,
    trials: int = 500,
    seed: int = 0,
    params: dict[str, Any] | None = None,
    subsets: int = DEFAULT_SUBSETS,
    n_jobs: int = 1,
    physics: bool = False,
    progress: Callable[[int], None] | None = None,
) -> Evaluation:
    """Evaluate ``method`` on ``scenario_name`` (see the module docstring).

    Parameters
    ----------
    demo_counts : list of int, optional
        Numbers of demonstrations; the scenario's own counts if omitted.
    n_jobs : int
        Worker processes (joblib); the result does not depend on it.
    progress : callable, optional
        Called with the number of trials just finished.

    Notes
    -----
    ``seconds`` of each count is measured: the time its workers spent fitting and
    deciding its trials, summed over the workers (so with ``n_jobs > 1`` the counts
    add up to more than the wall time).
    """
    spec = Spec(scenario_name, method, dict(params or {}), demo_counts)
    return evaluate_many([spec], trials, seed, subsets, n_jobs, physics, progress)[0]


def _public(params: dict[str, Any]) -> dict[str, Any]:
    """Parameters as they go into a report (the library by its template/expert names)."""
    out = {}
    for key, value in params.items():
        if key == "library" and value is not None:
            out[key] = {
                "templates": [t.name for t in value.templates],
                "experts": [e.name for e in value.experts],
            }
        else:
            out[key] = value
    return out
