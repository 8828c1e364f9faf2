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


def test_report_on_one_batch_of_rows_splits_within_it(measured, tmp_path, capsys):  # noqa: F811
    data, calibrated, _ = measured
    out = tmp_path / "batch"
    argv = [str(calibrated), str(data), "--out", str(out), "--rows", "100:300", "--sizes", "25", "--restarts", "0"]
    assert main(argv) == 0
    assert "rows 100:300: held-out errors (20 samples never fitted)" in (out / "table.md").read_text()
    capsys.readouterr()
    assert main([*argv[:4], "--rows", "100:300", "--calibrated", str(calibrated)]) == 2
    assert "--rows and --calibrated" in capsys.readouterr().err
    assert main([*argv[:4], "--rows", "100:5000"]) == 2  # past the file's 400 rows
    assert "not a range of rows" in capsys.readouterr().err


def test_report_with_apertures_scores_the_twin_with_its_apertures_fitted(tmp_path):
    from tests.test_apertures_fit import cut_samples

    data, calibrated, _ = cut_samples(tmp_path)
    out = tmp_path / "report"
    argv = [str(calibrated), str(data), "--out", str(out), "--calibrated", str(calibrated), "--apertures"]
    assert main(argv) == 0
    rows = {r["method"]: r for r in csv.DictReader(open(out / "table.csv"))}

    def right(row):  # share of the held-out losses called lost, less the share of spots called lost
        return float(row["lost_said_lost"]) - float(row["spot_said_lost"])

    assert right(rows["calibrated, apertures"]) > right(rows["calibrated, lost threshold"]) + 0.05


def test_the_levers_twin_from_25_samples_predicts_better_than_every_fit(reference_dir, tmp_path):
    # --levers: system1 laid out from the levers of 25 samples (benchmarks.levers_layout), and the same with
    # size slopes fitted on them; held out, both beat the polynomials and the MLP fitted to those 25
    from tests.conftest import REPO

    out = tmp_path / "levers"
    argv = [str(REPO / "beamlines" / "system1.yaml"), str(reference_dir / "system1_zemax.npz"), "--out", str(out)]
    assert main([*argv, "--sizes", "25", "--restarts", "0", "--levers"]) == 0
    wmae = {r["method"]: float(r["wmae_mean"]) for r in csv.DictReader(open(out / "table.csv"))}
    assert wmae["levers twin"] < 0.008  # mm (0.0073 measured 2026-12-25)
    others = ("linear", "quadratic, ridge", "quadratic, Huber", "MLP (paper)", "calibrated twin")
    assert wmae["levers twin"] < 0.5 * min(wmae[k] for k in others)
    assert wmae["levers twin + size slopes"] < 0.012


def test_levers_on_another_beamline_is_a_clear_error(reference_dir, tmp_path, capsys):
    from tests.conftest import REPO

    argv = [str(REPO / "beamlines" / "system2.yaml"), str(reference_dir / "system2_zemax.npz")]
    assert main([*argv, "--out", str(tmp_path / "r"), "--sizes", "25", "--levers"]) == 2
    assert "--levers: lays out system1 only" in capsys.readouterr().err
