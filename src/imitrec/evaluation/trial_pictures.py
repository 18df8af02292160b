"""Pictures of the first evaluation trials executed in MuJoCo: the start and the settled
state of each (the report's physics pictures).

The trials are drawn, fitted and decided as the evaluation does
(:mod:`imitrec.evaluation.trials`); the rendering is :mod:`imitrec.physics`'s.
"""

from __future__ import annotations

from pathlib import Path


def render_trials(
    scenario_name: str, out_dir, seed: int = 0, n: int = 3, method: str = "paper"
) -> list[tuple[Path, Path]]:
    """Execute and picture the first ``n`` trials of the evaluation of ``scenario_name``.

    Trial ``t`` is the evaluation's (:mod:`imitrec.evaluation.trials`, same ``seed``): test
    case ``t``, learnt from the demo subset ``t mod 10`` at the scenario's largest
    number of demonstrations.  Trials the method cannot decide are skipped.

    Parameters
    ----------
    scenario_name : str
    out_dir : path
        Created if needed; pictures ``physics_{scenario}_{method}_{t}_start.png``
        and ``physics_{scenario}_{method}_{t}_settled.png`` (``t`` from 1).
    seed : int
    n : int
        Number of trials.
    method : str
        Any ``--method`` name, or ``oracle``.

    Returns
    -------
    list of (start_png, settled_png) paths
    """
    from ..errors import InputError
    from ..physics import run_trial
    from ..physics._render import TrialRenderer, save_png
    from ..sim import get_scenario
    from .trials import DEFAULT_SUBSETS, draw, make_estimator, subset, subset_indices

    scenario = get_scenario(scenario_name)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = max(scenario.demo_counts)
    pool, cases = draw(scenario, n, seed)
    fitted: dict[int, object] = {}
    pictures = []
    for t, case in enumerate(cases):
        j = t % DEFAULT_SUBSETS
        if j not in fitted:
            indices = subset_indices(seed, scenario.pool_size, demos, j)
            estimator = make_estimator(method, scenario, {})
            fitted[j] = estimator.fit(subset(pool, indices))
        try:
            decision = fitted[j].reproduce(case.scene)
        except InputError:
            continue
        renderer = TrialRenderer(case, decision, entities=scenario.entities)
        physical, _ = run_trial(scenario, case, decision, on_frame=renderer)
        geometric = scenario.success(case, decision.goal)
        verdict = lambda ok: "success" if ok else "failure"  # noqa: E731
        stem = f"physics_{scenario.name}_{method}_{t + 1}"
        head = f"{scenario.name}, trial {t + 1} ({method}, {demos} demos): {decision.template}"
        start = save_png(
            renderer.images["start"], out_dir / f"{stem}_start.png", f"{head}: start", legend=True
        )
        settled = save_png(
            renderer.images["settled"],
            out_dir / f"{stem}_settled.png",
            f"settled: physical {verdict(physical)}, geometric {verdict(geometric)}",
        )
        pictures.append((start, settled))
    return pictures
