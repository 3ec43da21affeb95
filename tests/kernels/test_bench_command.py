import csv

import torch

from fastsegm.cli import main
from fastsegm.kernels.benchmark import COLUMNS, tanh_teacher_problem


def test_bench_kernels_writes_csv(tmp_path, capsys):
    out = tmp_path / "bench" / "kernels.csv"
    code = main(["-q", "bench-kernels", "--n", "300", "--d", "8", "--M", "40", "--n-test", "200", "--repeats", "2",
                 "--out", str(out)])
    assert code == 0
    with open(out, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == COLUMNS
    assert [r["method"] for r in rows] == ["falkon", "sklearn", "floor", "floor_float64"]
    ours, sklearn, floor, floor64 = rows
    ratio = float(sklearn["fit_s"]) / float(ours["fit_s"])
    assert abs(float(ours["fit_speedup_vs_sklearn"]) - ratio) < 1e-3 * ratio
    ratio64 = float(ours["fit_s"]) / float(floor64["fit_s"])
    assert abs(float(ours["fit_over_floor_float64"]) - ratio64) < 1e-3 * ratio64
    assert len(ours["fit_s_runs"].split(";")) == 2 and floor["accuracy"] == "" and floor64["accuracy"] == ""
    assert 0.5 <= float(ours["accuracy"]) <= 1.0
    # What is compared is labelled: FALKON iterates without an intercept, scikit-learn solves exactly with one.
    assert 1 <= int(ours["iterations"]) <= 20 and sklearn["iterations"] == ""
    assert "CG" in ours["solver"] and "exact" in sklearn["solver"]
    assert (ours["intercept"], sklearn["intercept"]) == ("none", "fitted")
    assert floor["dtype"] == "float32" and "float64" in floor64["dtype"] and "float64" in ours["dtype"]
    printed = capsys.readouterr().out
    assert "fit_x_sk" in printed and "fit/floor64" in printed and "no intercept" in printed


def test_bench_kernels_rejects_m_above_n(tmp_path, capsys):
    assert main(["bench-kernels", "--n", "100", "--M", "500", "--out", str(tmp_path / "x.csv")]) == 2
    assert "must be <= every n" in capsys.readouterr().err


def test_problem_is_not_linearly_separable():
    problem = tanh_teacher_problem(2000, 500, 32, seed=0)
    X, y = problem.X_train.double(), problem.y_train.double()
    design = torch.cat([X, X.new_ones(X.shape[0], 1)], 1)
    weights = torch.linalg.lstsq(design, y.unsqueeze(1)).solution
    linear_accuracy = float((torch.sign(design @ weights).squeeze(1) == y).double().mean())
    assert linear_accuracy < 0.65
    assert 0.35 < float((y > 0).double().mean()) < 0.65
