"""The docs' tables from a sweep's CSV: means and 95 % intervals per mode and x, the variant and federation
chosen, bad input in one line."""

import math
import subprocess
import sys

import pandas as pd

from experiments.table import main

T95_1 = 12.706  # Student's t, 1 degree of freedom: two seeds


def _csv(tmp_path, rows):
    columns = ["sweep", "mode", "fedavg", "x", "seed_index", "status", "accidents", "arrived"]
    pd.DataFrame(rows, columns=columns).to_csv(tmp_path / "flow_rate.csv", index=False)


def _rows(mode, fedavg, x, accidents, arrived):
    pairs = zip(accidents, arrived, strict=True)
    return [["flow_rate", mode, fedavg, x, i, "ok", a, b] for i, (a, b) in enumerate(pairs)]


def test_cells_are_mean_and_interval_and_zero_where_none_had_any(tmp_path, capsys):
    _csv(tmp_path, _rows("none", "none", 1000.0, [3, 5], [10, 12]) + _rows("v2n", "scalars", 1000.0, [0, 0], [20, 30])
         + _rows("v2n", "qtable", 1000.0, [7, 7], [1, 1]) + _rows("none", "none", 1200.0, [1, 1], [4, 4]))
    assert main(["flow_rate", "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("| merge flow rate (veh/h) | none: accidents | none: arrived | V2N: accidents | V2N: arrived |")
    half = T95_1 * math.sqrt(2) / math.sqrt(2)  # sample std of (a, a + 2) is sqrt(2)
    assert lines[2] == f"| 1000 | 4.0 ± {half:.1f} | 11 ± {half:.0f} | 0 | 25 ± {T95_1 * 5:.0f} |"
    assert lines[3] == "| 1200 | 1.0 ± 0.0 | 4 ± 0 | n/a | n/a |"  # no V2N run at 1200


def test_the_federation_chosen_is_that_of_the_modes_with_fl(tmp_path, capsys):
    _csv(tmp_path, _rows("none", "none", 1000.0, [3, 5], [10, 12]) + _rows("v2n", "scalars", 1000.0, [0, 0], [20, 30])
         + _rows("v2n", "qtable", 1000.0, [7, 7], [1, 1]))
    assert main(["flow_rate", "--out", str(tmp_path), "--fedavg", "qtable", "--metrics", "accidents"]) == 0
    assert capsys.readouterr().out.splitlines()[2] == f"| 1000 | 4.0 ± {T95_1:.1f} | 7.0 ± 0.0 |"


def test_accidents_by_cause_and_section_are_metrics_too(tmp_path, capsys):
    _csv(tmp_path, _rows("none", "none", 1000.0, [3, 5], [10, 12]))
    table = pd.read_csv(tmp_path / "flow_rate.csv").assign(accidents_merge_unknown=[3, 5], accidents_junction=[2, 2])
    table.to_csv(tmp_path / "flow_rate.csv", index=False)
    assert main(["flow_rate", "--out", str(tmp_path), "--metrics", "accidents_merge_unknown,accidents_junction"]) == 0
    assert capsys.readouterr().out.splitlines()[2] == f"| 1000 | 4.0 ± {T95_1:.1f} | 2.0 ± 0.0 |"


def test_an_unknown_metric_is_one_line_and_status_2(tmp_path):
    _csv(tmp_path, _rows("none", "none", 1000.0, [3, 5], [10, 12]))
    done = subprocess.run([sys.executable, "-m", "experiments.table", "flow_rate", "--out", str(tmp_path),
                           "--metrics", "accidents,speed"], capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith("experiments.table: error: argument --metrics: 'speed' is not one of accidents,")
    assert done.stderr.count("\n") == 1
