"""The evaluation protocol (section V), ``imitrec evaluate`` / ``imitrec paper``, baselines.

* results depend on the seed only: one worker or two, one spec at a time or many;
* the oracle (the true candidate forced, robust's reproduction) is never below the
  paper's method nor robust's;
* per-demo-count seconds are measured, not the total split evenly;
* ``imitrec evaluate --json`` prints exactly one JSON object, for every method;
* bad input exits 2 with one line on stderr and nothing on stdout;
* ``imitrec paper`` writes a report whose every figure exists;
* every baseline reproduces the shipped example; ``gaussian_product`` by hand.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from marks import fast_first

from imitrec.baselines.tpgmm import gaussian_product
from imitrec.cli import main
from imitrec.evaluation.trials import Spec, evaluate, evaluate_many
from imitrec.sim import get_scenario

PAPER_SCENARIOS = ["place_on_coaster", "reach_red_cup", "set_table", "set_table_no_fork"]
METHODS = ["paper", "robust", "nearest", "all-features", "tpgmm", "oracle"]
EXAMPLES = Path(__file__).parents[1] / "examples"
DEMOS = EXAMPLES / "place_cup_on_coaster.json"
SCENE = EXAMPLES / "scene.json"
#: The installed console script, beside the interpreter running the tests.
SCRIPT = Path(sys.executable).parent / "imitrec"
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [
    sys.executable, "-c", "import sys; from imitrec.cli import main; sys.exit(main())"
]  # fmt: skip
PNG = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv):
    """Run the command in-process; its exit status, stdout and stderr."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def numbers(evaluation) -> list[tuple]:
    """What an evaluation found, without its wall times."""
    return [(r.demos, r.trials, r.successes, r.templates) for r in evaluation.results]


# ------------------------------------------------------------------- protocol


@pytest.mark.parametrize(
    ("scenario", "method"), fast_first([("place_on_coaster", "paper"), ("set_table", "robust")])
)
def test_results_do_not_depend_on_the_number_of_workers(scenario, method):
    one = evaluate(scenario, method, [5, 6], trials=12, seed=3, n_jobs=1)
    two = evaluate(scenario, method, [5, 6], trials=12, seed=3, n_jobs=2)
    assert numbers(one) == numbers(two)
    assert [r.success_rate for r in one.results] == [r.success_rate for r in two.results]
    assert all(r.trials == 12 and sum(r.templates.values()) == 12 for r in one.results)


@pytest.mark.slow
def test_many_specs_at_once_equal_one_at_a_time():
    specs = [Spec("reach_red_cup", "paper", demo_counts=[5]), Spec("set_table", "nearest")]
    together = evaluate_many(specs, trials=10, seed=1)
    alone = [
        evaluate("reach_red_cup", "paper", [5], trials=10, seed=1),
        evaluate("set_table", "nearest", None, trials=10, seed=1),
    ]
    assert [numbers(e) for e in together] == [numbers(e) for e in alone]
    # set_table's own demo counts when none are given
    assert [r.demos for r in together[1].results] == list(get_scenario("set_table").demo_counts)


@pytest.mark.slow  # a whole report twice; make test checks the derived oracle (test_baselines)
@pytest.mark.parametrize("n_jobs", [1, 2])
def test_oracle_sharing_robust_fit_and_reused_jobs_change_no_result(monkeypatch, n_jobs):
    """robust and oracle on one subset share a fit; a second call with the same
    ``decided`` runs nothing again: the same numbers as each evaluated alone."""
    import imitrec.evaluation.trials as trials

    counts = [5, 10]
    specs = [Spec("place_on_coaster", m, demo_counts=counts) for m in ("robust", "oracle")]
    decided: dict = {}
    together = evaluate_many(specs, trials=10, seed=2, n_jobs=n_jobs, decided=decided)
    alone = [
        evaluate("place_on_coaster", m, counts, trials=10, seed=2) for m in ("robust", "oracle")
    ]
    assert [numbers(e) for e in together] == [numbers(e) for e in alone]
    assert len(decided) == 2 * 2 * 10  # every job of both methods

    def refuse(*args, **kwargs):
        raise AssertionError("a job was run again")

    monkeypatch.setattr(trials, "run_chunk", refuse)
    again = evaluate_many(specs[:1], trials=10, seed=2, decided=decided)
    assert numbers(again[0]) == numbers(together[0])


def test_a_shorter_section_takes_the_first_rows_of_a_longer_ones_jobs(monkeypatch):
    """The ablation's robust on fewer trials than section V's: the first rows of section
    V's jobs, the same numbers as evaluated alone on those trials."""
    import imitrec.evaluation.trials as trials

    spec = Spec("reach_red_cup", "paper", demo_counts=[5])
    decided: dict = {}
    evaluate_many([spec], trials=20, seed=3, decided=decided)
    alone = evaluate("reach_red_cup", "paper", [5], trials=12, seed=3)

    def refuse(*args, **kwargs):
        raise AssertionError("a job was run again")

    monkeypatch.setattr(trials, "run_chunk", refuse)
    shorter = evaluate_many(
        [Spec("reach_red_cup", "paper", demo_counts=[5])], 12, 3, decided=decided
    )
    assert numbers(shorter[0]) == numbers(alone)
    with pytest.raises(AssertionError, match="run again"):  # a longer one is not in it
        evaluate_many([Spec("reach_red_cup", "paper", demo_counts=[5])], 30, 3, decided=decided)


def test_a_method_that_cannot_learn_from_a_subset_decides_nothing(monkeypatch):
    """An InputError of ``fit`` (on a worker too) fails that subset's trials as (none)."""
    import imitrec.evaluation.trials as trials
    from imitrec.errors import InputError

    class Unfit:
        def fit(self, demos):
            raise InputError(demos.source, "", "no expert recommends any template")

    monkeypatch.setattr(trials, "make_estimator", lambda *args: Unfit())
    result = evaluate("place_on_coaster", "paper", [5], trials=4, seed=0)
    assert numbers(result) == [(5, 4, 0, {"(none)": 4})]


def test_draws_are_kept_and_the_same_in_chunks_and_workers(monkeypatch):
    """draw_many: test case t from its own generator, so chunks, workers and a longer
    draw give the same cases; a second call draws nothing new."""
    from imitrec.evaluation import trials

    scenario = get_scenario("reach_red_cup")
    monkeypatch.setattr(trials, "_DRAWN", {})
    monkeypatch.setattr(trials, "DRAW_CHUNK", 2)
    pool, cases = trials.draw_many([scenario], 5, 3, n_jobs=2)["reach_red_cup"]
    assert len(cases) == 5
    for t, case in enumerate(cases):
        alone = scenario.test_case(np.random.default_rng([3, 1, t]))
        for name, pose in alone.scene.poses.items():
            np.testing.assert_array_equal(case.scene.poses[name], pose)
    fresh = scenario.demonstration_pool(np.random.default_rng([3, 0]))
    for ours, theirs in zip(pool.demonstrations, fresh.demonstrations, strict=True):
        for name, track in theirs.poses.items():
            np.testing.assert_array_equal(ours.poses[name], track)
    more_pool, more = trials.draw_many([scenario], 7, 3)["reach_red_cup"]
    assert more_pool is pool and len(more) == 7  # two more drawn, the five kept
    assert all(a is b for a, b in zip(more[:5], cases, strict=True))
    _, fewer = trials.draw(scenario, 3, 3)
    assert len(fewer) == 3 and all(a is b for a, b in zip(fewer, cases[:3], strict=True))


def test_one_task_per_subset_and_its_packed_cases_give_the_same_rows():
    """subset_tasks: every job of one scenario, demo count and subset in one task, in order
    of first job; packed_chunks (pool and cases pickled, as sent to a worker) decides as
    timed_chunks on the objects, robust's fit shared with the oracle."""
    import pickle

    from imitrec.evaluation import trials

    chunk = ("place_on_coaster", "paper")
    jobs = [(0, 5, chunk, 0), (0, 5, chunk, 1), (1, 5, chunk, 0), (1, 6, chunk, 0)]
    jobs.append((2, 5, ("set_table", "paper"), 0))
    assert trials.subset_tasks(jobs, [0, 1, 2, 3, 4]) == [[0, 2], [1], [3], [4]]
    assert trials.subset_tasks(jobs, [1, 2]) == [[1], [2]]

    scenario = get_scenario("place_on_coaster")
    pool, cases = trials.draw(scenario, 6, 0)
    indices = trials.subset_indices(0, scenario.pool_size, 5, 1)
    mine = cases[1::3]
    methods = ("oracle", "robust", "nearest")
    flags = [False] * len(mine)
    plain = trials.timed_chunks(
        [(scenario.name, m, {}, pool, indices, mine, flags) for m in methods]
    )
    packed = trials.packed_chunks(
        pickle.dumps(pool),
        pickle.dumps(mine),
        [(scenario.name, m, {}, indices, flags) for m in methods],
    )
    assert [rows for _, rows in packed] == [rows for _, rows in plain]
    alone = [trials.run_chunk(scenario.name, m, {}, pool, indices, mine) for m in methods]
    assert [rows for _, rows in plain] == alone


def test_finished_is_called_once_per_scenario_in_order():
    said = []
    specs = [
        Spec("reach_red_cup", "nearest", {}, [5]),
        Spec("place_on_coaster", "nearest", {}, [5]),
    ]
    specs.append(Spec("reach_red_cup", "paper", {}, [5]))
    evaluate_many(specs, trials=3, subsets=2, finished=said.append)
    assert said == ["reach_red_cup", "place_on_coaster"]


def test_another_seed_draws_other_cases():
    a = evaluate("set_table", "paper", [5], trials=20, seed=0)
    b = evaluate("set_table", "paper", [5], trials=20, seed=1)
    assert numbers(a) != numbers(b)


@pytest.mark.parametrize("name", fast_first(["set_table", "heavy_noise", "place_on_coaster"]))
def test_the_oracle_is_an_upper_bound_of_robust(name):
    counts = [5]
    robust, oracle = evaluate_many(
        [Spec(name, "robust", demo_counts=counts), Spec(name, "oracle", demo_counts=counts)],
        trials=30,
        seed=0,
    )
    template = get_scenario(name).oracle[0]
    r, o = robust.results[0], oracle.results[0]
    assert o.success_rate >= r.success_rate
    assert o.templates == {template: 30}
    # where robust chose the true template, both made the same decision
    if r.templates.get(template) == 30:
        assert o.successes == r.successes


def test_seconds_are_measured_per_demo_count():
    result = evaluate("set_table", "paper", [5, 12], trials=10, seed=0)
    seconds = [r.seconds for r in result.results]
    assert all(s > 0 for s in seconds)
    assert seconds[0] != pytest.approx(seconds[1], rel=1e-9)  # not one total split in two


@pytest.mark.parametrize("name", fast_first(PAPER_SCENARIOS, "reach_red_cup"))
def test_the_oracle_is_never_below_the_paper(name):
    largest = max(get_scenario(name).demo_counts)
    counts = sorted({5, largest})
    paper, oracle = evaluate_many(
        [Spec(name, "paper", demo_counts=counts), Spec(name, "oracle", demo_counts=counts)],
        trials=40,
        seed=0,
    )
    template = get_scenario(name).oracle[0]
    for p, o in zip(paper.results, oracle.results, strict=True):
        assert p.demos == o.demos and p.trials == o.trials == 40
        assert o.success_rate >= p.success_rate, f"{name}, {p.demos} demonstrations"
        assert o.templates == {template: 40}


# ------------------------------------------------------------- the JSON contract


@pytest.mark.parametrize("method", fast_first(METHODS))
def test_evaluate_prints_one_json_object(method):
    done = subprocess.run(
        [*COMMAND, "evaluate", "place_on_coaster", "--demos", "5,6", "--trials", "20"]
        + ["--json", "--jobs", "1", "--method", method],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.endswith("\n") and done.stdout.count("\n") == 1
    document, end = json.JSONDecoder().raw_decode(done.stdout)
    assert done.stdout[end:] == "\n"  # nothing after the one object
    assert document["scenario"] == "place_on_coaster" and document["method"] == method
    assert [r["demos"] for r in document["results"]] == [5, 6]
    for result in document["results"]:
        assert {"demos", "trials", "success_rate", "templates"} <= set(result)
        assert result["trials"] == 20
        assert sum(result["templates"].values()) == 20
        assert 0.0 <= result["success_rate"] <= 1.0
        assert round(result["success_rate"] * 20) == pytest.approx(result["success_rate"] * 20)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["no_such_scenario"], "unknown scenario 'no_such_scenario'"),
        (["place_on_coaster", "--method", "magic"], "unknown method 'magic'"),
        (["place_on_coaster", "--demos", "1"], "1 demonstrations: place_on_coaster has 2 to 10"),
        (["place_on_coaster", "--demos", "5,11"], "11 demonstrations"),
        (["place_on_coaster", "--demos", "5,x"], "cannot read '5,x'"),
        (["place_on_coaster", "--trials", "0"], "must be at least 1 and at most 1e+07, got 0"),
    ],
    ids=["scenario", "method", "one-demo", "beyond-pool", "unreadable", "no-trials"],
)
def test_evaluate_bad_input_exits_2(capsys, argv, message):
    code, out, err = run(capsys, "evaluate", *argv, "--json", "--jobs", "1")
    assert code == 2
    assert out == ""
    assert len(err.splitlines()) == 1 and err.startswith("imitrec: ")
    assert message in err


# ---------------------------------------------------------------------- report


@pytest.mark.slow  # the whole paper command: make test checks its parts
def test_paper_writes_the_report_and_its_figures(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "report"
    code, stdout, err = run(
        capsys,
        "paper",
        "-o",
        out,
        "--trials",
        5,
        "--scenarios",
        "place_on_coaster,set_table_no_fork",
        "--methods",
        "paper,robust",
        "--jobs",
        1,
    )
    assert code == 0, err
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "| demos | `paper` | `robust` | reported by Abdo et al. |" in report
    assert "## How to read this" in report and "**fallback**" in report
    assert "place_on_coaster with 5: " in report  # the gap from the paper, measured
    # not a terminal: a line per section and progress within the long one
    lines = err.splitlines()
    assert re.match(r"imitrec paper: about [\d a-z]+ on 1 idle core\(s\) \(.* of CPU: ", lines[0])
    assert "estimated from the work planned" in lines[0]
    assert lines[1].startswith("imitrec paper: section V: 2 scenario(s) x 2 method(s)")
    assert "section V, 5 trials: within ±" in report  # how precise, from the counts
    assert re.search(
        r"^imitrec paper: section V: place_on_coaster done \(1/2\) \[\d+ s\]$", err, re.M
    )
    assert err.index("place_on_coaster done (1/2)") < err.index("set_table_no_fork done (2/2)")
    assert "imitrec paper: section V, reproductions: 0/" in err
    assert re.search(r"section V, reproductions: (\d+)/\1 done in", err)
    assert "imitrec paper: place_on_coaster: tables and figures" in err
    assert "imitrec paper: Fig. 2, two features for one new start" in err
    assert "## place_on_coaster" in report and "## set_table_no_fork" in report
    # the paper's own figures beside ours: 75.8 % (5) and 93.6 % (10); 82 % (12)
    assert re.search(r"^\| 5 \| [\d.]+ \| [\d.]+ \| 75\.8 \|$", report, re.M)
    assert re.search(r"^\| 10 \| [\d.]+ \| [\d.]+ \| 93\.6 \|$", report, re.M)
    assert re.search(r"^\| 12 \| [\d.]+ \| [\d.]+ \| 82\.0 \|$", report, re.M)
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert len(images) >= 5  # two success plots, four template plots, Fig. 2
    for name in images:
        path = out / name
        assert path.is_file(), name
        assert path.read_bytes()[:8] == PNG, name
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert results["trials"] == 5 and results["seed"] == 0
    pairs = [(e["scenario"], e["method"]) for e in results["evaluations"]]
    assert pairs == [
        ("place_on_coaster", "paper"),
        ("place_on_coaster", "robust"),
        ("set_table_no_fork", "paper"),
        ("set_table_no_fork", "robust"),
    ]
    for evaluation in results["evaluations"]:
        for r in evaluation["results"]:
            assert r["trials"] == 5 and sum(r["templates"].values()) == 5
    # the table shows what results.json holds
    coaster = {e["method"]: e for e in results["evaluations"][:2]}
    for r_paper, r_robust in zip(
        coaster["paper"]["results"], coaster["robust"]["results"], strict=True
    ):
        row = f"| {r_paper['demos']} | {100 * r_paper['success_rate']:.1f} | "
        row += f"{100 * r_robust['success_rate']:.1f} |"
        assert row in report


def test_paper_rejects_an_unknown_method(tmp_path, capsys):
    code, out, err = run(capsys, "paper", "-o", tmp_path / "r", "--trials", 2, "--methods", "magic")
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert "unknown method 'magic'" in err


# -------------------------------------------------------------------- baselines


@pytest.mark.parametrize("method", ["paper", "robust", "nearest", "all-features", "tpgmm"])
def test_every_method_reproduces_the_shipped_example(capsys, method):
    code, out, err = run(capsys, "reproduce", DEMOS, SCENE, "--method", method)
    assert code == 0, err
    lines = out.splitlines()
    assert len(lines) == 1
    decision = json.loads(lines[0])
    assert decision["method"] == method
    for entity in ("gripper", "cup"):
        pose = decision["goal"][entity]
        values = np.array([*pose["position"], *pose["orientation"]])
        assert values.shape == (7,) and np.isfinite(values).all()
        assert np.linalg.norm(values[3:]) == pytest.approx(1.0, abs=1e-9)


def test_the_oracle_is_for_evaluation_only(capsys):
    code, out, err = run(capsys, "reproduce", DEMOS, SCENE, "--method", "oracle")
    assert code == 2 and out == "" and "unknown method 'oracle'" in err


def test_gaussian_product_in_one_dimension():
    # N(1, 4) N(4, 1): precision 1/4 + 1 = 5/4, mean (1/4 + 4) / (5/4) = 3.4
    mean, covariance = gaussian_product(np.array([[1.0], [4.0]]), np.array([[[4.0]], [[1.0]]]))
    np.testing.assert_allclose(mean, [3.4])
    np.testing.assert_allclose(covariance, [[0.8]])


def test_gaussian_product_of_diagonal_gaussians_is_per_axis():
    rng = np.random.default_rng(0)
    for _ in range(20):
        means = rng.normal(size=(3, 4))
        variances = rng.uniform(0.1, 2.0, size=(3, 4))
        mean, covariance = gaussian_product(means, np.stack([np.diag(v) for v in variances]))
        precision = (1 / variances).sum(axis=0)
        np.testing.assert_allclose(mean, (means / variances).sum(axis=0) / precision)
        np.testing.assert_allclose(covariance, np.diag(1 / precision), atol=1e-12)
    # one Gaussian is its own product
    one = np.array([[[2.0, 0.5], [0.5, 1.0]]])
    mean, covariance = gaussian_product(np.array([[0.3, -0.7]]), one)
    np.testing.assert_allclose(mean, [0.3, -0.7])
    np.testing.assert_allclose(covariance, one[0])
