"""fastsegm job-times: a run's benchmark files summed per rule, on hand-written Snakemake benchmark files."""

from __future__ import annotations

import csv

import pytest

from fastsegm.cli import main
from fastsegm.job_times import job_times, read_benchmark

HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


def _benchmark(path, wall: float, cpu: str = "1.0", rss: str = "100.0") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + f"{wall}\t0:00:01\t{rss}\t1\t1\t1\t0\t0\t50\t{cpu}\n")


def _run(tmp_path):
    root = tmp_path / "benchmarks"
    for job, wall in (("a_trial0", 10.0), ("a_trial1", 30.0), ("b_trial0", 20.0)):
        _benchmark(root / "train_method" / f"{job}.tsv", wall, cpu=str(wall / 2))
    _benchmark(root / "pretrain_feature_model.tsv", 50.0, cpu="90.0", rss="NA")
    return root


def test_a_row_per_rule_costliest_first(tmp_path):
    rows = job_times(_run(tmp_path))
    assert [r["rule"] for r in rows] == ["train_method", "pretrain_feature_model"]
    train = rows[0]
    assert (train["jobs"], train["median_s"], train["max_s"], train["sum_s"]) == (3, 20.0, 30.0, 60.0)
    assert (train["cpu_sum_s"], train["max_rss_mb"]) == (30.0, 100.0)
    assert rows[1]["max_rss_mb"] is None  # NA: unknown, not 0


def test_the_command_prints_the_table_and_writes_the_csv(tmp_path, capsys):
    out = tmp_path / "job_times.csv"
    assert main(["job-times", "--benchmarks", str(_run(tmp_path)), "--out-csv", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[0].split() == ["rule", "jobs", "median_s", "max_s", "sum_s", "cpu_sum_s", "max_rss_mb"]
    assert "4 jobs, 110 s of job wall time (1.8 min; on 2 cores at least 0.9 min)" in printed
    rows = list(csv.DictReader(out.open()))
    assert rows[0] == {"rule": "train_method", "jobs": "3", "median_s": "20.0", "max_s": "30.0", "sum_s": "60.0",
                       "cpu_sum_s": "30.0", "max_rss_mb": "100.0"}
    assert rows[1]["max_rss_mb"] == ""


def test_bad_benchmark_folders_and_files_are_named(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="benchmark folder .*absent does not exist"):
        job_times(tmp_path / "absent")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="empty: no benchmark file"):
        job_times(tmp_path / "empty")
    other = tmp_path / "other.tsv"
    other.write_text("wall\n1\n")
    with pytest.raises(ValueError, match=r"other\.tsv: not a Snakemake benchmark file"):
        read_benchmark(other)
    header_only = tmp_path / "header_only.tsv"
    header_only.write_text(HEADER)
    with pytest.raises(ValueError, match=r"header_only\.tsv: a benchmark file without a measurement"):
        read_benchmark(header_only)
    bad = tmp_path / "bad" / "rule" / "job.tsv"
    _benchmark(bad, "soon")
    assert main(["job-times", "--benchmarks", str(tmp_path / "bad")]) == 2
    assert "job.tsv: column s is not a number: 'soon'" in capsys.readouterr().err
