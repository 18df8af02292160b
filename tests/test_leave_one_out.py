"""Leave-one-out on real and constructed demonstrations (``imitrec leave-one-out``).

On the pbdlib recording (nine drawn reaches towards a moving target; a point with no
orientation and two task frames), through the real commands: ``import-pbdlib`` then
``leave-one-out --json``.  The robust method's median goal error must be below the
task-parameterized Gaussian's and the paper's.  On a constructed set (two frames,
exact relations, 0.5 mm noise) robust's errors are at the noise level.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from factories import place_on_coaster, reaching, write_demonstrations

from imitrec.cli import main
from imitrec.errors import InputError
from imitrec.evaluation.leave_one_out import leave_one_out, start_scene
from imitrec.evaluation.trials import subset

HERE = Path(__file__).resolve()
#: the copy shipped in examples/pbdlib; else shared/ beside the workspace or the clone.
CANDIDATES = [
    HERE.parents[1] / "examples/pbdlib/reach_target.npy",
    HERE.parents[2] / "shared/data/pbdlib/reach_target.npy",
    HERE.parents[1].parent / "shared/data/pbdlib/reach_target.npy",
]
PBDLIB = next((p for p in CANDIDATES if p.is_file()), None)
needs_pbdlib = pytest.mark.skipif(PBDLIB is None, reason="shared/data/pbdlib not present")


def run(capsys, *argv):
    """Run the command in-process; its exit status, stdout and stderr."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@needs_pbdlib
def test_pbdlib_robust_beats_tpgmm_and_the_paper(tmp_path, capsys):
    demos = tmp_path / "reach_target.json"
    code, _, err = run(capsys, "import-pbdlib", PBDLIB, "-o", demos)
    assert code == 0, err
    code, out, err = run(
        capsys,
        "leave-one-out",
        demos,
        "--methods",
        "paper,robust,tpgmm",
        "--tolerance",
        4,
        "--json",
    )
    assert code == 0, err
    document = json.loads(out)
    assert document["tolerance"] == 4
    results = {r["method"]: r for r in document["results"]}
    assert list(results) == ["paper", "robust", "tpgmm"]
    median = {}
    for method, result in results.items():
        assert len(result["trials"]) == 9
        errors = [t["error"] for t in result["trials"]]
        assert result["median_error"] == pytest.approx(float(np.median(errors)))
        assert result["within_tolerance"] == sum(e <= 4 for e in errors)
        median[method] = result["median_error"]
    # observed: robust 2.13, tpgmm 3.19, paper 51.7 (canvas units)
    assert median["robust"] < median["tpgmm"]
    assert median["robust"] < median["paper"]
    assert results["robust"]["within_tolerance"] >= results["tpgmm"]["within_tolerance"]


@pytest.mark.parametrize("build", [place_on_coaster, reaching], ids=["place", "reach"])
def test_constructed_demonstrations_give_small_errors_for_robust(build):
    demos = build(np.random.default_rng(1))
    robust = leave_one_out(demos, "robust")
    nearest = leave_one_out(demos, "nearest")
    assert robust.demonstrations == [d.name for d in demos.demonstrations]
    assert len(robust.errors) == len(demos.demonstrations) == 8
    # 0.5 mm marker noise: observed at most 1.4 mm
    assert max(robust.errors) < 0.005
    assert robust.within(0.005) == 8
    # replaying the nearest demonstration misses by centimetres: the check can fail
    assert np.median(nearest.errors) > 0.05


def test_the_start_scene_is_the_first_sample():
    demos = place_on_coaster(np.random.default_rng(1), n=3)
    scene = start_scene(demos, 1)
    for name, track in demos.demonstrations[1].poses.items():
        np.testing.assert_array_equal(scene.poses[name], track[0])
    assert scene.frame == demos.frame


def test_fewer_than_three_demonstrations(tmp_path, capsys):
    demos = place_on_coaster(np.random.default_rng(1), n=3)
    two = subset(demos, [0, 1])
    with pytest.raises(InputError, match="leave-one-out needs 3 demonstrations"):
        leave_one_out(two, "robust")
    path = write_demonstrations(tmp_path / "two.json", two)
    code, out, err = run(capsys, "leave-one-out", path, "--json")
    assert code == 2
    assert out == ""
    assert len(err.splitlines()) == 1 and "leave-one-out needs 3 demonstrations" in err


def test_unknown_method(tmp_path, capsys):
    path = write_demonstrations(
        tmp_path / "d.json", place_on_coaster(np.random.default_rng(1), n=3)
    )
    code, out, err = run(capsys, "leave-one-out", path, "--methods", "paper,magic")
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert "unknown method 'magic'" in err
