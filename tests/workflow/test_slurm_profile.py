"""The micro DAG gives the same results through workflow/profiles/slurm as through the local profile.

Needs a running SLURM cluster whose jobs see this machine's /tmp (CI starts a one-node cluster with
.ci/start_slurm.sh); skipped, with the reason, when `sinfo` is missing, fails, or shows no usable
node; not part of the default run (`python -m pytest -m slurm tests/workflow`). The local
reference is the session's micro DAG run (`micro_run` of conftest.py, from a copy of the
workflow); the SLURM run works in another copy with `--profile workflow/profiles/slurm`, under
`timeout -k` (the plugin can wait forever on a cluster it cannot query). The test knows no rule:
whatever `rule all` builds is compared.

What is compared (the rule the helpers below implement):
- results/{run}/ and paper_figures/{run}/ hold the same files in both runs, leaving out the
  folders logs/, benchmarks/ and timings/ (clock readings, host names).
- Under results/{run}/, every text file is compared, except files whose path says they hold
  clock readings (`timing` or `provenance` in the file or a folder name: phase timings, the
  run's date, host and git revision) or come from a model cut at a wall-clock budget (`budget` in
  the name, e.g. the `budgets` variant). JSON files are compared as data, without the keys that
  hold clock readings or name the machine: `provenance`, and keys with a word (split on `_`) in
  VOLATILE_WORDS (e.g. `train_s`, `date`, `host`, and a stream's `phases`, `keeps_up`,
  `behind_from`); a JSON whose `meta.budget_s` is set is skipped
  (a wall-clock budget result).
  CSV files are compared cell by cell, without VOLATILE_WORDS columns and without rows whose
  `budget_s` is set. Other text files are compared byte for byte. Binary files (model weights,
  images) are compared by presence only: they may embed provenance.
- results/{run}/results.csv, when the DAG writes it, has mAP* columns, equal to the last digit.
paper_figures/{run}/ is compared by presence only: its tables, claims and report hold timings.

Environment: FASTSEGM_SLURM_TEST_TIMEOUT (seconds per DAG run, default 1800).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from .conftest import MICRO as MICRO_CONFIG
from .conftest import REPO, checkout_env, copy_workflow

#: Same thread cap in both runs (the local profile's `cores`), so that both compute alike.
MAX_THREADS = 2
TIMEOUT_S = int(os.environ.get("FASTSEGM_SLURM_TEST_TIMEOUT", "1800"))
#: SLURM node states in which a submitted job will start.
USABLE_STATES = ("idle", "mixed", "allocated", "completing")

#: Folders anywhere under results/{run}/ or paper_figures/{run}/ that are not compared at all.
EXCLUDED_DIRS = frozenset({"logs", "benchmarks", "timings", ".snakemake"})
#: A file whose name, or a folder's name in its path, holds one of these is not compared by content:
#: it holds clock readings, or comes from a model cut at a wall-clock budget.
EXCLUDED_NAME_PARTS = ("timing", "provenance", "budget")
#: JSON keys / CSV columns with one of these `_`-separated words hold clock readings or name the
#: machine ("s" is the project's suffix for seconds: train_s, budget_s).
#: The stream's measurements depend on the clock too: its phases (seconds), whether extraction kept
#: up with the rate, from which frame it fell behind, its backlog.
VOLATILE_WORDS = frozenset({"provenance", "date", "time", "times", "timing", "timings", "timestamp",
                            "seconds", "s", "elapsed", "wall", "fps", "host", "hostname", "device",
                            "phases", "behind", "backlog", "keeps", "kept"})


def slurm_skip_reason() -> str | None:
    """Why SLURM cannot run the test here (None when a node can take jobs)."""
    if shutil.which("sinfo") is None:
        return "SLURM not installed (no sinfo on PATH); .ci/start_slurm.sh starts a one-node cluster"
    try:
        done = subprocess.run(["sinfo", "--noheader", "--format=%T"], capture_output=True,
                              text=True, timeout=30)
    except subprocess.TimeoutExpired:
        return "SLURM not answering: sinfo timed out after 30 s"
    if done.returncode != 0:
        return f"SLURM not running: sinfo failed ({done.stderr.strip() or done.returncode})"
    states = done.stdout.split()
    if not any(state.rstrip("*~#!%$@^-") in USABLE_STATES for state in states):
        return f"no SLURM node can take jobs (node states: {states or 'none'})"
    return None


def volatile(name: str) -> bool:
    """Whether a JSON key or CSV column holds a clock reading or names the machine."""
    return any(word in VOLATILE_WORDS for word in str(name).lower().split("_"))


def stable_json(value):
    """`value` (parsed JSON) without its volatile keys, recursively."""
    if isinstance(value, dict):
        return {k: stable_json(v) for k, v in value.items() if not volatile(k)}
    if isinstance(value, list):
        return [stable_json(v) for v in value]
    return value


def stable_csv(text: str) -> list[list[str]]:
    """Rows of a CSV (header first) without volatile columns and without wall-clock-budget rows."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return rows
    header = rows[0]
    budget = header.index("budget_s") if "budget_s" in header else None
    keep = [i for i, name in enumerate(header) if not volatile(name)]
    return [[row[i] if i < len(row) else "" for i in keep] for n, row in enumerate(rows)
            if n == 0 or budget is None or budget >= len(row) or row[budget] == ""]


def read_text(path: Path) -> str | None:
    """The file's text, or None for a binary file (NUL bytes or not UTF-8)."""
    data = path.read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def output_files(root: Path) -> set[str]:
    """Paths (relative to `root`) of the files under `root` outside EXCLUDED_DIRS."""
    if not root.is_dir():
        return set()
    return {path.relative_to(root).as_posix() for path in root.rglob("*")
            if path.is_file() and not EXCLUDED_DIRS.intersection(path.relative_to(root).parts[:-1])}


def content_difference(local: Path, remote: Path, root: Path) -> str | None:
    """How two outputs of the same name differ under the comparison rule (None when they agree).

    `root` is the folder `local` lies in (results/{run}/ of the local run): only the names of the
    path below it decide the exclusions."""
    names = [name.lower() for name in local.relative_to(root).parts]
    if any(part in name for part in EXCLUDED_NAME_PARTS for name in names):
        return None
    a, b = read_text(local), read_text(remote)
    if a is None or b is None:
        return None if (a is None) == (b is None) else "text in one run, binary in the other"
    if local.suffix == ".json":
        a_data, b_data = json.loads(a), json.loads(b)
        if isinstance(a_data, dict) and (a_data.get("meta") or {}).get("budget_s") is not None:
            return None
        if stable_json(a_data) != stable_json(b_data):
            return "JSON data differ (volatile keys left out)"
        return None
    if local.suffix == ".csv":
        a_rows, b_rows = stable_csv(a), stable_csv(b)
        if a_rows != b_rows:
            diff = next((f"row {i}: {x} != {y}" for i, (x, y) in enumerate(zip(a_rows, b_rows))
                         if x != y), f"{len(a_rows)} rows != {len(b_rows)} rows")
            return f"CSV cells differ (volatile columns left out), {diff}"
        return None
    if a != b:
        line = next((i + 1 for i, (x, y) in enumerate(zip(a.splitlines(), b.splitlines()))
                     if x != y), min(len(a.splitlines()), len(b.splitlines())) + 1)
        return f"text differs from line {line}"
    return None


def metric_rows(path: Path) -> list[dict[str, str]]:
    """The mAP* cells of results.csv, row by row (raw strings: exact comparison)."""
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    columns = [c for c in (rows[0] if rows else {}) if c.startswith("mAP")]
    assert columns, f"{path}: no mAP* column in results.csv"
    budget = "budget_s" in rows[0]
    return [{c: row[c] for c in columns} for row in rows if not budget or row["budget_s"] == ""]


def cancel_leftover_jobs(workdir: Path) -> None:
    """Cancel the SLURM jobs this test submitted from `workdir` (left queued after a timeout)."""
    listed = subprocess.run(["squeue", "--noheader", "--format=%i %Z"], capture_output=True,
                            text=True, timeout=30)
    ids = [line.split()[0] for line in listed.stdout.splitlines()
           if len(line.split()) == 2 and Path(line.split()[1]).is_relative_to(workdir)]
    if ids:
        subprocess.run(["scancel", *ids], capture_output=True, timeout=30)


def run_snakemake(workdir: Path, profile: str) -> float:
    """Run the micro DAG in `workdir` with a profile, under `timeout -k`; its wall time in seconds.

    Fails the test with the end of Snakemake's output (and of any kept SLURM job log) when the
    run fails or times out."""
    command = ["timeout", "-k", "10", str(TIMEOUT_S), sys.executable, "-m", "snakemake",
               "--profile", profile, "--configfile", MICRO_CONFIG, "--max-threads", str(MAX_THREADS)]
    start = time.monotonic()
    done = subprocess.run(command, cwd=workdir, capture_output=True, text=True,
                          timeout=TIMEOUT_S + 60, env=checkout_env())
    seconds = time.monotonic() - start
    (workdir / "snakemake_output.txt").write_text(done.stdout + done.stderr)
    if done.returncode != 0:
        # The failed jobs' own logs (Snakemake names them in "log: ... (check log file(s)") and
        # the SLURM logs the plugin keeps for failed jobs.
        named = re.findall(r"log: (\S+) \(check log file", done.stdout + done.stderr)
        logs = [workdir / name for name in dict.fromkeys(named)]
        logs += sorted((workdir / ".snakemake" / "slurm_logs").rglob("*.log"))
        job_logs = "".join(f"\n--- {log}\n{log.read_text(errors='replace')[-1500:]}"
                           for log in logs if log.is_file())
        reason = (f"timed out after {TIMEOUT_S} s (FASTSEGM_SLURM_TEST_TIMEOUT)"
                  if done.returncode in (124, 137) else f"exit status {done.returncode}")
        pytest.fail(f"snakemake --profile {profile} in {workdir}: {reason}\n"
                    f"{(done.stdout + done.stderr)[-6000:]}{job_logs[-6000:]}")
    return seconds


@pytest.mark.slurm
def test_micro_dag_same_results_locally_and_on_slurm(tmp_path, request):
    reason = slurm_skip_reason()
    if reason:
        pytest.skip(reason)
    run = yaml.safe_load((REPO / MICRO_CONFIG).read_text())["run"]
    # The local reference is the session's micro DAG run (conftest.micro_run), already done when
    # the DAG tests ran in this session.
    local, _plan, local_s = request.getfixturevalue("micro_run")
    remote = copy_workflow(tmp_path / "slurm")
    try:
        slurm_s = run_snakemake(remote, "workflow/profiles/slurm")
    finally:
        cancel_leftover_jobs(remote)
    print(f"micro DAG: local {local_s:.1f} s, SLURM {slurm_s:.1f} s")

    for top in (f"results/{run}", f"paper_figures/{run}"):
        local_files, remote_files = output_files(local / top), output_files(remote / top)
        assert local_files == remote_files, (
            f"{top}: only local: {sorted(local_files - remote_files)}; "
            f"only SLURM: {sorted(remote_files - local_files)}")
    results = f"results/{run}"
    assert output_files(local / results), f"the micro DAG wrote nothing under {results}/"
    differences = [f"{name}: {why}" for name in sorted(output_files(local / results))
                   if (why := content_difference(local / results / name, remote / results / name,
                                                 local / results))]
    assert not differences, "local and SLURM outputs differ:\n" + "\n".join(differences)

    table = local / results / "results.csv"
    if table.exists():
        assert metric_rows(table) == metric_rows(remote / results / "results.csv")


# The comparison rule itself, on small inputs (these run without SLURM).


def test_volatile_names_are_words_not_substrings():
    assert volatile("train_s") and volatile("provenance") and volatile("date") and volatile("host")
    assert not volatile("candidates") and not volatile("mAP50_segm") and not volatile("seed")
    # A stream's clock-dependent measurements (stream.json, results.csv's stream columns).
    assert all(volatile(k) for k in ("phases", "keeps_up", "behind_from", "fell_behind", "backlog_at_end",
                                     "stream_kept_up", "stream_extraction_fps", "last_frame_to_model_s"))
    assert not volatile("frames") and not volatile("queue_size")


def test_stable_json_drops_volatile_keys_recursively():
    data = {"meta": {"seed": 1, "budget_s": None}, "mAP50_segm": 12.5,
            "provenance": {"date": "now"}, "stages": [{"name": "fit", "wall_s": 3.2}]}
    assert stable_json(data) == {"meta": {"seed": 1}, "mAP50_segm": 12.5, "stages": [{"name": "fit"}]}


def test_stable_csv_drops_timing_columns_and_budget_rows():
    text = "method,budget_s,mAP50_segm,train_s\nours,,10.0,1.5\nfull,30,5.0,30.2\n"
    assert stable_csv(text) == [["method", "mAP50_segm"], ["ours", "10.0"]]
    assert stable_csv("") == []


def test_content_difference_rules(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    cases = {  # name: (local text, SLURM text, differs?)
        "m.json": ('{"mAP50_segm": 1.0, "provenance": {"host": "x"}}', '{"mAP50_segm": 1.0}', False),
        "n.json": ('{"mAP50_segm": 1.0}', '{"mAP50_segm": 1.5}', True),
        "b.json": ('{"meta": {"budget_s": 2}, "mAP50_segm": 1}', '{"meta": {"budget_s": 2}, "mAP50_segm": 3}',
                   False),
        "timing.csv": ("phase,wall_s\nfit,1\n", "phase,wall_s\nfit,2\n", False),
        "provenance.json": ('{"git_revision": "a"}', '{"git_revision": "b"}', False),
        "r.csv": ("method,mAP70_bbox\nours,1\n", "method,mAP70_bbox\nours,2\n", True),
        "train.txt": ("a\nb\n", "a\nc\n", True),
        "val.txt": ("a\n", "a\n", False),
    }
    for name, (x, y, _) in cases.items():
        (a / name).write_text(x)
        (b / name).write_text(y)
    (a / "w.bin").write_bytes(b"\0\1")
    (b / "w.bin").write_bytes(b"\0\2")
    found = {name: content_difference(a / name, b / name, a) is not None for name in cases}
    assert found == {name: differs for name, (_, _, differs) in cases.items()}
    assert content_difference(a / "w.bin", b / "w.bin", a) is None
    for folder in ("budgets", "x"):  # a wall-clock-budget variant's folder is left out
        (a / folder).mkdir(), (b / folder).mkdir()
        (a / folder / "model.json").write_text("[1]")
        (b / folder / "model.json").write_text("[2]")
    assert content_difference(a / "budgets" / "model.json", b / "budgets" / "model.json", a) is None
    assert content_difference(a / "x" / "model.json", b / "x" / "model.json", a) is not None


def test_output_files_leaves_out_logs_and_benchmarks(tmp_path):
    for name in ("splits/x/train.txt", "logs/synth.log", "benchmarks/synth.tsv", "a/timings/t.csv"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("x")
    assert output_files(tmp_path) == {"splits/x/train.txt"}
    assert output_files(tmp_path / "missing") == set()


def test_metric_rows_needs_map_columns(tmp_path):
    table = tmp_path / "results.csv"
    table.write_text("method,budget_s,mAP50_segm,train_s\nours,,10.0,1.5\nfull,30,5.0,2\n")
    assert metric_rows(table) == [{"mAP50_segm": "10.0"}]
    table.write_text("method,train_s\nours,1.5\n")
    with pytest.raises(AssertionError, match="no mAP"):
        metric_rows(table)
