"""Where a workflow run's time went: its Snakemake benchmark files -> one row per rule. Torch-free.

Every rule of the DAG writes a benchmark file, `results/{run}/benchmarks/{rule}.tsv` or
`benchmarks/{rule}/{job}.tsv` (one per job), with Snakemake's columns: `s` (wall seconds),
`cpu_time` (CPU seconds of the job's processes as Snakemake samples them, every few seconds: a
short job's is an undercount), `max_rss` (MB), ... A rule's row sums its jobs:
how many, the median and the largest job's wall time, the sum of the jobs' wall and CPU seconds,
and the largest resident memory. The sum of wall seconds over 2 cores, plus what ran alone, is the
floor of the run's wall time on 2 cores; the rows say which rules to make cheaper.
"""

from __future__ import annotations

import csv
import io
import os
import statistics
from pathlib import Path
from typing import Any

from fastsegm.atomic import write_text

COLUMNS = ("rule", "jobs", "median_s", "max_s", "sum_s", "cpu_sum_s", "max_rss_mb")


def _number(path: Path, row: dict[str, str], column: str) -> float | None:
    text = (row.get(column) or "").strip()
    if text in ("", "NA", "-"):
        return None
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{path}: column {column} is not a number: {text!r}") from None


def read_benchmark(path: str | os.PathLike) -> dict[str, float | None]:
    """The first measurement of a Snakemake benchmark file: wall `s`, `cpu_time`, `max_rss`.
    Raises ValueError naming the file when it has no `s` column or no row."""
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle, delimiter="\t")
        if "s" not in (reader.fieldnames or ()):
            raise ValueError(f"{path}: not a Snakemake benchmark file (no column 's')")
        row = next(reader, None)
    if row is None:
        raise ValueError(f"{path}: a benchmark file without a measurement")
    wall = _number(path, row, "s")
    if wall is None:
        raise ValueError(f"{path}: no wall time in column s")
    return {"s": wall, "cpu_time": _number(path, row, "cpu_time"), "max_rss": _number(path, row, "max_rss")}


def job_times(benchmarks: str | os.PathLike) -> list[dict[str, Any]]:
    """One row per rule (COLUMNS) of the benchmark files under `benchmarks`, the costliest (sum of
    wall seconds) first. Raises FileNotFoundError for a missing folder, ValueError for one without
    a benchmark file or a bad file (naming it)."""
    root = Path(benchmarks)
    if not root.is_dir():
        raise FileNotFoundError(f"benchmark folder {root} does not exist")
    jobs: dict[str, list[dict[str, float | None]]] = {}
    for path in sorted(root.rglob("*.tsv")):
        relative = path.relative_to(root)
        rule = relative.parts[0] if len(relative.parts) > 1 else path.stem
        jobs.setdefault(rule, []).append(read_benchmark(path))
    if not jobs:
        raise ValueError(f"{root}: no benchmark file (*.tsv)")
    rows = []
    for rule, measured in jobs.items():
        walls = [m["s"] for m in measured]
        cpus = [m["cpu_time"] for m in measured if m["cpu_time"] is not None]
        rss = [m["max_rss"] for m in measured if m["max_rss"] is not None]
        rows.append({"rule": rule, "jobs": len(measured), "median_s": statistics.median(walls), "max_s": max(walls),
                     "sum_s": sum(walls), "cpu_sum_s": sum(cpus) if cpus else None,
                     "max_rss_mb": max(rss) if rss else None})
    return sorted(rows, key=lambda row: (-row["sum_s"], row["rule"]))


def _cell(value: Any) -> str:
    if value is None:
        return ""
    return f"{value:.1f}" if isinstance(value, float) else str(value)


def job_times_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    writer.writerows([_cell(row[c]) for c in COLUMNS] for row in rows)
    return buffer.getvalue()


def job_times_text(rows: list[dict[str, Any]]) -> str:
    """An aligned table for a terminal or a CI log, with the totals underneath."""
    widths = [max(len(c), *(len(_cell(r[c])) for r in rows)) for c in COLUMNS]
    lines = ["  ".join(c.ljust(w) for c, w in zip(COLUMNS, widths))]
    lines += ["  ".join(_cell(r[c]).rjust(w) if i else _cell(r[c]).ljust(w) for i, (c, w) in enumerate(zip(COLUMNS, widths)))
              for r in rows]
    total = sum(r["sum_s"] for r in rows)
    lines.append(f"{sum(r['jobs'] for r in rows)} jobs, {total:.0f} s of job wall time "
                 f"({total / 60:.1f} min; on 2 cores at least {total / 120:.1f} min)")
    return "\n".join(lines)


def write_job_times(rows: list[dict[str, Any]], out_csv: str | os.PathLike) -> None:
    write_text(out_csv, job_times_csv(rows))
