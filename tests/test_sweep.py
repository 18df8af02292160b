"""``imitrec sweep``: the grid, the table and figure, and both backends."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from imitrec.cli import main
from imitrec.evaluation.sweep import Grid

SCRIPT = Path(sys.executable).parent / "imitrec"
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [
    sys.executable, "-c", "import sys; from imitrec.cli import main; sys.exit(main())"
]  # fmt: skip
#: A small grid: 2 methods x 2 alphas x 1 scenario x 2 demo counts, 4 trials a point.
GRID = [
    "--methods", "paper,nearest", "--alpha", "0.25,1", "--scenarios", "place_on_coaster",
    "--demos", "3,5", "--trials", "4", "--seed", "3", "--subsets", "2",
]  # fmt: skip
COLUMNS = [
    "scenario", "method", "alpha", "bin_length", "bin_angle", "demos", "trials",
    "successes", "success_rate", "no_decision", "top_template", "templates",
]  # fmt: skip


def read_rows(path: Path) -> list[dict]:
    with path.open(encoding="utf-8", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_grid_is_every_combination():
    grid = Grid(
        methods=("paper", "robust"),
        alphas=(0.25, 0.5, 1.0),
        bin_lengths=(0.01, 0.02),
        scenarios=("place_on_coaster", "set_table"),
        demos=(5, 10),
    )
    specs = grid.specs()
    assert len(specs) == 2 * 3 * 2 * 1 * 2  # the demo counts are inside each spec
    assert all(spec.demo_counts == [5, 10] for spec in specs)
    assert {(s.params["alpha"], s.params["bin_length"]) for s in specs} == {
        (a, b) for a in (0.25, 0.5, 1.0) for b in (0.01, 0.02)
    }
    assert grid.swept() == ["alpha", "bin_length", "demos"]


def test_local_sweep_writes_the_table_and_the_figure(tmp_path, capsys):
    table = tmp_path / "sweep.csv"
    assert main(["sweep", *GRID, "-o", str(table), "--jobs", "1"]) == 0
    assert "wrote" in capsys.readouterr().out
    rows = read_rows(table)
    with table.open(encoding="utf-8") as handle:
        assert handle.readline().strip().split(",") == COLUMNS
    assert len(rows) == 2 * 2 * 2
    assert {(r["method"], r["alpha"], r["demos"]) for r in rows} == {
        (m, a, d) for m in ("paper", "nearest") for a in ("0.25", "1.0") for d in ("3", "5")
    }
    for row in rows:
        assert row["scenario"] == "place_on_coaster"
        assert int(row["trials"]) == 4
        assert 0 <= int(row["successes"]) <= 4
        assert float(row["success_rate"]) == pytest.approx(int(row["successes"]) / 4)
        counts = [int(item.rsplit(":", 1)[1]) for item in row["templates"].split(";")]
        assert sum(counts) == 4
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv", "sweep.png"]


@pytest.mark.slow
def test_local_processes_and_a_dask_cluster_give_the_same_table(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    local = tmp_path / "local.csv"
    on_dask = tmp_path / "dask.csv"
    done = subprocess.run(
        [*COMMAND, "sweep", *GRID, "-o", str(local), "--jobs", "2"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    # workers in this process, reached over TCP on loopback by the command's own process
    with distributed.LocalCluster(
        n_workers=2,
        processes=False,
        threads_per_worker=1,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=":0",
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        done = subprocess.run(
            [*COMMAND, "sweep", *GRID, "-o", str(on_dask), "--scheduler", address],
            capture_output=True,
            text=True,
        )
    assert done.returncode == 0, done.stderr
    assert on_dask.read_text(encoding="utf-8") == local.read_text(encoding="utf-8")
    assert on_dask.with_suffix(".png").exists()


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--alpha", "0.5,nan", "--alpha: must be a finite number, got nan"),
        ("--alpha", "0.5,big", "--alpha: expected a number, got 'big'"),
        (
            "--bin-length",
            "0.02,-0.01",
            "--bin-length: must be at least 1e-06 and at most 1e+06 (length unit), got -0.01",
        ),
        ("--bin-angle", "400", "--bin-angle: must be at least 0.001 and at most 360 degrees"),
        ("--demos", "1", "--demos: 1 demonstrations: place_on_coaster has 2 to 10"),
        ("--demos", "5,x", "--demos: expected a whole number, got 'x'"),
        ("--methods", "paper,psychic", "--methods: unknown method 'psychic'"),
        ("--scenarios", "moon_landing", "unknown scenario 'moon_landing'"),
        ("--trials", "0", "--trials: must be at least 1 and at most 1e+07, got 0"),
        ("--alpha", ",", "--alpha: no value given"),
    ],
)
def test_bad_grid_values_exit_2_with_one_line_and_no_file(tmp_path, capsys, option, value, message):
    table = tmp_path / "sweep.csv"
    code = main(["sweep", "--trials", "2", "--demos", "5", option, value, "-o", str(table)])
    out, err = capsys.readouterr()
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert message in err
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_table_fails_before_any_work(tmp_path, capsys):
    code = main(["sweep", "--trials", "2", "-o", str(tmp_path / "missing" / "sweep.csv")])
    assert code == 2
    assert "no such directory" in capsys.readouterr().err
