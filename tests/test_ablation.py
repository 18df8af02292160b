"""The ablation of ``robust`` (:mod:`imitrec.ablation`): its variants, its table, the report."""

from __future__ import annotations

import json

import numpy as np
from test_evaluation import run

from imitrec.ablation import ablation_table, ablation_variants, run_ablation
from imitrec.evaluation import evaluate
from imitrec.methods import make_method
from imitrec.sim import get_scenario


def test_variants_switch_each_robust_option_back_to_the_paper_alone():
    variants = dict(ablation_variants())
    assert variants.pop("robust") == {}
    assert set(variants) >= {
        "smoothing=0.0",
        "bin_scale=None",
        "context_weight=0.0",
        "neighbours=1",
        "denoise=False",
        "grasp_prior=False",
        "regression=False",
    }
    paper = make_method("paper")
    for params in variants.values():
        ((option, value),) = params.items()
        robust = make_method("robust", **params)
        expected = getattr(paper, option)
        assert getattr(robust, option) == (0 if expected is None else expected)
        # every other option keeps robust's value
        for other, _ in ablation_variants()[1:]:
            name = other.split("=")[0]
            if name != option:
                assert getattr(robust, name) == getattr(make_method("robust"), name)


def test_bin_scale_zero_is_the_paper_bins():
    pool = get_scenario("place_on_coaster").demonstration_pool(np.random.default_rng(0))
    assert make_method("robust", bin_scale=0).fit(pool).bin_length_ == 0.02
    assert make_method("robust").fit(pool).bin_length_ != 0.02


def test_ablation_runs_the_same_cases_as_evaluate():
    scenario = get_scenario("set_table")
    results = run_ablation([scenario], trials=6, seed=0)
    assert [label for label, _ in results] == [label for label, _ in ablation_variants()]
    robust = results[0][1][0]
    assert [r.demos for r in robust.results] == [5, 12]
    plain = evaluate("set_table", "robust", [5, 12], trials=6, seed=0)
    assert [r.successes for r in robust.results] == [r.successes for r in plain.results]
    context_off = dict(results)["context_weight=0.0"][0]
    again = evaluate("set_table", "robust", [5, 12], trials=6, seed=0, params={"context_weight": 0})
    assert [r.successes for r in context_off.results] == [r.successes for r in again.results]
    table = ablation_table(results)
    assert table[0].startswith("| scenario | demos | `robust` | `smoothing=0.0` |")
    assert len(table) == 2 + 2 and table[2].startswith("| set_table | 5 | ")


def test_paper_ablation_section_and_numbers(tmp_path, capsys):
    out = tmp_path / "r"
    code, _, err = run(
        capsys,
        "paper",
        "-o",
        out,
        "--trials",
        3,
        "--scenarios",
        "reach_red_cup",
        "--methods",
        "robust",
        "--ablation",
    )
    assert code == 0, err
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Ablation: what each option of `robust` is worth" in report
    assert "| reach_red_cup | 5 | " in report.split("## Ablation")[1]
    document = json.loads((out / "results.json").read_text(encoding="utf-8"))["ablation"]
    labels = [v["label"] for v in document["variants"]]
    assert labels == [label for label, _ in ablation_variants()]
    for variant in document["variants"]:
        (evaluation,) = variant["evaluations"]
        assert [r["trials"] for r in evaluation["results"]] == [3, 3]
