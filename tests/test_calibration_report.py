"""benchmarks.calibration_report on a committed-style calibrated file: every model's row, and the lost rates."""

import csv

from benchmarks.calibration_report import main
from tests.test_lost_threshold import TRUE_FRACTION, measured  # noqa: F401  (the fixture)


def test_report_scores_each_model_and_the_fitted_lost_threshold(measured, tmp_path):  # noqa: F811
    data, calibrated, valid = measured
    out = tmp_path / "report"
    assert main([str(calibrated), str(data), "--out", str(out), "--calibrated", str(calibrated)]) == 0
    rows = {r["method"]: r for r in csv.DictReader(open(out / "table.csv"))}
    expected = {"drawing", "linear", "quadratic, ridge", "quadratic, Huber", "MLP (paper)"}
    expected |= {"calibrated twin", "calibrated, geometry only", "calibrated, lost threshold"}
    assert set(rows) == expected
    # the file's camera gives up below 5 % of the beam, the data's below 60 %: fitted, the twin calls them lost
    assert float(rows["calibrated twin"]["lost_said_lost"]) < 1.0
    assert float(rows["calibrated, lost threshold"]["lost_said_lost"]) == 1.0
    assert float(rows["calibrated, lost threshold"]["min_arrived_fraction"]) >= TRUE_FRACTION
    assert float(rows["quadratic, Huber"]["lost_said_lost"]) == 0.0  # a polynomial never says lost
    assert {"table.md", "data_efficiency.png", "command.txt"} <= {p.name for p in out.iterdir()}
