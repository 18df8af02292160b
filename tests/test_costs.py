"""The report's estimate of its own run time: priced from the work it plans."""

import re

from imitrec.evaluation.costs import duration, estimate, unit_costs
from imitrec.evaluation.report import estimate_line, plan_report
from imitrec.sim import SCENARIOS, TASK_SCENARIOS


def test_every_built_in_scenario_has_measured_costs():
    costs = unit_costs()
    assert set(costs["scenarios"]) == set(SCENARIOS)
    assert set(costs["tasks"]) == set(TASK_SCENARIOS)
    assert estimate(plan_report("r", physics=True, ablation=True, pbdlib="x.npy")).measured


def test_the_estimate_grows_with_the_work_planned():
    small = estimate(plan_report("r", trials=100, n_jobs=2))
    large = estimate(plan_report("r", trials=500, n_jobs=2))
    assert large.parallel["section V"] > 1.5 * small.parallel["section V"] > 0
    physics = estimate(plan_report("r", trials=100, n_jobs=2, physics=True, physics_trials=50))
    more = estimate(plan_report("r", trials=100, n_jobs=2, physics=True, physics_trials=100))
    assert more.parallel["MuJoCo, section V"] == 2 * physics.parallel["MuJoCo, section V"]
    assert "ablation" not in physics.parallel
    assert small.wall(2, cores=2) < small.wall(1, cores=2)  # two workers share it


def test_the_first_line_gives_the_estimate():
    plan = plan_report("r", scenarios=["place_on_coaster"], n_jobs=1)
    line = estimate_line(plan)
    wall = duration(estimate(plan).wall(1))
    assert line.startswith(f"imitrec paper: about {wall} on 1 idle core(s) (")
    assert re.search(r"section V \d", line)


def test_durations_read_as_minutes_and_seconds():
    assert duration(45.4) == "45 s"
    assert duration(225) == "3 min 45 s"
