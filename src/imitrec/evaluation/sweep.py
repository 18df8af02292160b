"""Parameter sweeps: success rates over a grid of methods, parameters and scenarios.

A :class:`Grid` is the product methods x ``alpha`` x bin lengths x bin angles x
scenarios x demo counts.  Every point is one evaluation of :mod:`imitrec.evaluation.trials`
(the paper's protocol: the same pool, subsets and test cases for every method and
parameter, drawn from the seed alone), and the whole grid runs as one
:func:`~imitrec.evaluation.trials.evaluate_many` call -- on local processes (joblib) or on a
Dask cluster (joblib's ``dask`` backend), with the same results either way: every
random draw depends on the seed, never on where or in which order a job ran.

:func:`run_sweep` returns one :class:`SweepRow` per grid point; :func:`write_sweep`
writes them as a table (CSV, or Parquet when ``pyarrow`` is installed) and a figure
of success against the swept parameter, both or neither.
"""

from __future__ import annotations

import csv
import io
import itertools
import os
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from ..errors import InputError
from ..method.parameters import DEFAULT_ALPHA, DEFAULT_BIN_ANGLE, DEFAULT_BIN_LENGTH
from .trials import DEFAULT_SUBSETS, NO_DECISION, Spec, evaluate_many

#: The parameters a grid may sweep, in the order the figure prefers for its x axis.
SWEPT = ("alpha", "bin_length", "bin_angle", "demos")


@dataclass(frozen=True)
class Grid:
    """The points of a sweep: every combination of the values below.

    ``demos`` empty means each scenario's own demo counts.
    """

    methods: tuple[str, ...]
    alphas: tuple[float, ...] = (DEFAULT_ALPHA,)
    bin_lengths: tuple[float, ...] = (DEFAULT_BIN_LENGTH,)
    bin_angles: tuple[float, ...] = (DEFAULT_BIN_ANGLE,)
    scenarios: tuple[str, ...] = ("place_on_coaster",)
    demos: tuple[int, ...] = ()
    trials: int = 100
    seed: int = 0
    subsets: int = DEFAULT_SUBSETS

    def check(self) -> None:
        """Raise :class:`InputError` naming the option of the first bad value."""
        from ..methods import method_names
        from ..sim import get_scenario

        known = [*method_names(), "oracle"]
        for method in self.methods:
            if method not in known:
                raise InputError(
                    "--methods", "", f"unknown method {method!r} (known: {', '.join(known)})"
                )
        from ..options import check_value

        for option, values in (
            ("--alpha", self.alphas),
            ("--bin-length", self.bin_lengths),
            ("--bin-angle", self.bin_angles),
        ):
            for value in values:
                check_value(option, value)  # the ranges of the single-valued options
        for name in self.scenarios:
            scenario = get_scenario(name)
            for n in self.demos:
                if not 2 <= n <= scenario.pool_size:
                    raise InputError(
                        "--demos", "", f"{n} demonstrations: {name} has 2 to {scenario.pool_size}"
                    )
        if self.trials < 1:
            raise InputError("--trials", "", f"must be at least 1, got {self.trials}")
        if self.subsets < 1:
            raise InputError("--subsets", "", f"must be at least 1, got {self.subsets}")
        for option, values in (
            ("--methods", self.methods),
            ("--alpha", self.alphas),
            ("--bin-length", self.bin_lengths),
            ("--bin-angle", self.bin_angles),
            ("--scenarios", self.scenarios),
        ):
            if not values:
                raise InputError(option, "", "no value given")

    def specs(self) -> list[Spec]:
        """One evaluation per (scenario, method, alpha, bin length, bin angle)."""
        return [
            Spec(
                scenario,
                method,
                {"alpha": alpha, "bin_length": length, "bin_angle": angle},
                list(self.demos) or None,
            )
            for scenario, method, alpha, length, angle in itertools.product(
                self.scenarios, self.methods, self.alphas, self.bin_lengths, self.bin_angles
            )
        ]

    def swept(self) -> list[str]:
        """The parameters that take more than one value, in :data:`SWEPT` order."""
        sizes = {
            "alpha": len(self.alphas),
            "bin_length": len(self.bin_lengths),
            "bin_angle": len(self.bin_angles),
            "demos": len(self.demos),
        }
        return [name for name in SWEPT if sizes[name] > 1]


@dataclass(frozen=True)
class SweepRow:
    """The result at one grid point (one row of the table)."""

    scenario: str
    method: str
    alpha: float
    bin_length: float
    bin_angle: float
    demos: int
    trials: int
    successes: int
    success_rate: float
    no_decision: int
    top_template: str
    templates: str  # "name:count;..." most chosen first


COLUMNS = tuple(f.name for f in fields(SweepRow))


def parse_values(text: str | None, option: str, kind: type, default: tuple) -> tuple:
    """``"0.25,0.5,1"`` -> a tuple of ``kind``; ``None`` gives ``default``."""
    if text is None:
        return default
    values = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            values.append(kind(part))
        except ValueError:
            what = "a whole number" if kind is int else "a number"
            raise InputError(option, "", f"expected {what}, got {part!r}") from None
    if not values:
        raise InputError(option, "", "no value given")
    return tuple(values)


def parse_names(text: str | None, option: str, default: tuple[str, ...]) -> tuple[str, ...]:
    if text is None:
        return default
    names = tuple(part.strip() for part in text.split(",") if part.strip())
    if not names:
        raise InputError(option, "", "no value given")
    return names


def run_sweep(
    grid: Grid,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[SweepRow]:
    """Evaluate every point of ``grid``; rows in grid order.

    Parameters
    ----------
    n_jobs : int
        Local worker processes (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:port``): the jobs run on its
        workers, which need imitrec installed.  Needs ``dask[distributed]``.
    """
    grid.check()
    specs = grid.specs()
    if scheduler is None:
        evaluations = evaluate_many(
            specs, grid.trials, grid.seed, grid.subsets, n_jobs=n_jobs, progress=progress
        )
    else:
        evaluations = _on_dask(scheduler, specs, grid, progress)
    rows = []
    for spec, evaluation in zip(specs, evaluations, strict=True):
        for result in evaluation.results:
            ranked = list(result.templates.items())
            chosen = [(t, n) for t, n in ranked if t != NO_DECISION]
            rows.append(
                SweepRow(
                    scenario=spec.scenario,
                    method=spec.method,
                    alpha=spec.params["alpha"],
                    bin_length=spec.params["bin_length"],
                    bin_angle=spec.params["bin_angle"],
                    demos=result.demos,
                    trials=result.trials,
                    successes=result.successes,
                    success_rate=result.success_rate,
                    no_decision=result.templates.get(NO_DECISION, 0),
                    top_template=chosen[0][0] if chosen else NO_DECISION,
                    templates=";".join(f"{t}:{n}" for t, n in ranked),
                )
            )
    return rows


def _on_dask(scheduler: str, specs: list[Spec], grid: Grid, progress) -> list:
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError(
            "--scheduler", "", "needs dask.distributed: pip install 'imitrec[dask]'"
        ) from None
    from joblib import parallel_config

    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as error:
        raise InputError("--scheduler", "", f"cannot reach {scheduler} ({error})") from None
    with client, parallel_config(backend="dask"):
        return evaluate_many(
            specs, grid.trials, grid.seed, grid.subsets, n_jobs=-1, progress=progress
        )


# ------------------------------------------------------------------- writing


def table_text(rows: list[SweepRow]) -> str:
    """The rows as CSV, with a header of :data:`COLUMNS`."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(asdict(row))
    return buffer.getvalue()


def plot_sweep(rows: list[SweepRow], grid: Grid, path: Path) -> None:
    """Success against the first swept parameter, one panel per scenario, one line per
    method (and per value of any other swept parameter)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    swept = grid.swept()
    x_name = swept[0] if swept else "demos"
    others = [name for name in swept if name != x_name]
    figure, axes = plt.subplots(
        1, len(grid.scenarios), figsize=(5.0 * len(grid.scenarios), 3.6), squeeze=False
    )
    for axis, scenario in zip(axes[0], grid.scenarios, strict=True):
        mine = [r for r in rows if r.scenario == scenario]
        lines: dict[tuple, list[SweepRow]] = {}
        for row in mine:
            key = (row.method, *(getattr(row, name) for name in others))
            lines.setdefault(key, []).append(row)
        for key, group in lines.items():
            group = sorted(group, key=lambda r: getattr(r, x_name))
            label = ", ".join([key[0], *(f"{n}={v}" for n, v in zip(others, key[1:], strict=True))])
            axis.plot(
                [getattr(r, x_name) for r in group],
                [100 * r.success_rate for r in group],
                marker="o",
                ms=3,
                label=label,
            )
        if x_name in ("alpha", "bin_length") and _log_spaced([getattr(r, x_name) for r in mine]):
            axis.set_xscale("log")
        axis.set_xlabel(x_name.replace("_", " "))
        axis.set_ylabel("success rate (%)")
        axis.set_ylim(-2, 102)
        axis.set_title(scenario)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, loc="lower right")
    figure.suptitle(f"imitrec sweep: {grid.trials} trials per point, seed {grid.seed}", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)


def _log_spaced(values: list[float]) -> bool:
    positive = [v for v in values if v > 0]
    return len(positive) == len(values) and len(set(values)) > 2 and max(values) / min(values) >= 8


def check_output(table: str | Path) -> None:
    """:class:`InputError` if the table cannot be written there (before any work is done)."""
    table = Path(table)
    directory = table.parent if str(table.parent) else Path(".")
    if table.is_dir():
        raise InputError(str(table), "", "is a directory, not a file")
    if not directory.is_dir():
        raise InputError(str(table), "", "cannot write (no such directory)")
    from ..files import check_output as writable

    writable(table)
    writable(table.with_suffix(".png"))
    if table.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError(str(table), "", "Parquet needs pyarrow (or write .csv)") from None


def write_sweep(rows: list[SweepRow], grid: Grid, table: str | Path) -> tuple[Path, Path]:
    """Write the table at ``table`` (``.parquet``: Parquet, else CSV) and the figure beside
    it (the same name, ``.png``); both appear together, through temporary files and
    renames, or neither does."""
    table = Path(table)
    check_output(table)
    figure = table.with_suffix(".png")
    directory = table.parent if str(table.parent) else Path(".")
    parquet = table.suffix.lower() == ".parquet"
    temporary = []
    try:
        for suffix in (table.suffix, ".png"):
            try:
                fd, name = tempfile.mkstemp(prefix=f".{table.stem}.", suffix=suffix, dir=directory)
            except OSError as error:
                raise InputError(str(table), "", f"cannot write ({error.strerror})") from None
            os.close(fd)
            temporary.append(Path(name))
        table_tmp, figure_tmp = temporary
        if parquet:
            import pyarrow as pa
            import pyarrow.parquet as pq

            columns = {name: [getattr(r, name) for r in rows] for name in COLUMNS}
            pq.write_table(pa.table(columns), table_tmp)
        else:
            table_tmp.write_text(table_text(rows), encoding="utf-8")
        plot_sweep(rows, grid, figure_tmp)
        umask = os.umask(0)
        os.umask(umask)
        for tmp, final in ((figure_tmp, figure), (table_tmp, table)):
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, final)
    finally:
        for tmp in temporary:
            if tmp.exists():
                tmp.unlink()
    return table, figure
