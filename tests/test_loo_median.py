"""The table of ``imitrec leave-one-out`` shows the same median as ``--json``."""

import json
import re

import numpy as np
import pytest
from factories import place_on_coaster, write_demonstrations

from imitrec.cli import main


@pytest.mark.slow
def test_table_median_is_the_json_median(tmp_path, capsys):
    # eight demonstrations: the median is the mean of the two middle errors
    path = write_demonstrations(tmp_path / "d.json", place_on_coaster(np.random.default_rng(1)))
    assert main(["leave-one-out", str(path), "--methods", "robust", "--json"]) == 0
    median = json.loads(capsys.readouterr().out)["results"][0]["median_error"]
    assert main(["leave-one-out", str(path), "--methods", "robust"]) == 0
    table = capsys.readouterr().out
    row = next(line for line in table.splitlines() if line.lstrip("│ ").startswith("median"))
    shown = float(re.findall(r"[\d.]+(?:e-?\d+)?", row)[-1])
    assert shown == float(f"{median:.3g}")
