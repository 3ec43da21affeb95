"""The paper's published numbers (published.yaml) as Cells, so tables and claims treat them like data."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import yaml

from fastsegm.reporting.cells import Cell, ResultSet, Stat, VALUE_KEYS
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.durations import parse_hms


def load_yaml_resource(path: str | Path | None, default_name: str) -> tuple[dict[str, Any], str]:
    """A YAML mapping from `path`, or the package's own `default_name`; returns (data, where)."""
    if path is None:
        text = resources.files("fastsegm.reporting").joinpath(default_name).read_text(encoding="utf-8")
        where = f"fastsegm/reporting/{default_name}"
    else:
        where = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise FileNotFoundError(f"{path} does not exist") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{where}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping at the top level")
    return data, where


def load_published(path: str | Path | None = None) -> dict[str, Any]:
    """The published numbers (the package's published.yaml by default), checked.

    Raises ValueError naming the entry when a section is missing, a metric is not [mean, std] or a
    train time does not parse.
    """
    data, where = load_yaml_resource(path, "published.yaml")
    for section in ("datasets", "counterparts", "benchmark", "shuffling", "stream", "tables", "trials"):
        if section not in data:
            raise ValueError(f"{where}: missing section {section!r}")
    for section in ("benchmark", "shuffling"):
        for dataset, rows in data[section].items():
            for name, row in rows.items():
                _check_row(row, f"{where}: {section}.{dataset}.{name}", require_all=True)
    for dataset, methods in data["stream"].items():
        for method, points in methods.items():
            for i, point in enumerate(points):
                _check_row(point, f"{where}: stream.{dataset}.{method}[{i}]", require_all=False)
    for table, spec in data["tables"].items():
        for key in ("paper", "dataset", "title", "rows"):
            if key not in spec:
                raise ValueError(f"{where}: tables.{table} lacks {key!r}")
    data["_where"] = where
    return data


def _check_row(row: Any, where: str, require_all: bool) -> None:
    if not isinstance(row, Mapping):
        raise ValueError(f"{where}: expected a mapping of metrics")
    for key in METRIC_KEYS:
        if key not in row:
            if require_all:
                raise ValueError(f"{where}: lacks {key}")
            continue
        value = row[key]
        if not (isinstance(value, list) and len(value) == 2 and isinstance(value[0], (int, float))
                and (value[1] is None or isinstance(value[1], (int, float)))):
            raise ValueError(f"{where}.{key} = {value!r}: expected [mean, std] (std may be null)")
    if "train_time" in row:
        try:
            parse_hms(row["train_time"])
        except ValueError as exc:
            raise ValueError(f"{where}.train_time: {exc}") from None
    elif require_all:
        raise ValueError(f"{where}: lacks train_time")


def _published_cell(name: str, dataset: str, row: Mapping[str, Any], trials: int) -> Cell:
    values = {key: Stat(None, None, 0) for key in VALUE_KEYS}
    for key in METRIC_KEYS:
        if key in row:
            mean, std = row[key]
            values[key] = Stat(float(mean), None if std is None else float(std), trials)
    if "train_time" in row:
        values["train_time_s"] = Stat(parse_hms(row["train_time"]), None, trials)
    if "after_acquisition_s" in row:
        values["after_acquisition_s"] = Stat(float(row["after_acquisition_s"]), None, trials)
    config = {"method": name.split("@")[0], "variant": None, "n_B": row.get("n_B"),
              "budget_s": row.get("budget_s"), "shuffle": None}
    return Cell(name, dataset, values, tuple(range(trials)), trials, config, note="paper")


def published_results(published: Mapping[str, Any]) -> ResultSet:
    """The published numbers as a ResultSet over the paper's datasets (ycbv, ho3d).

    App. C's Ours row is Ours' benchmark row, so the shuffling cells add only the baselines' rows.
    """
    trials = int(published["trials"])
    cells: dict[str, dict[str, Cell]] = {}
    curves: dict[str, dict[str, list[Cell]]] = {}
    for section in ("benchmark", "shuffling"):
        for dataset, rows in published[section].items():
            for name, row in rows.items():
                cells.setdefault(dataset, {})[name] = _published_cell(name, dataset, row, trials)
    for dataset, methods in published["stream"].items():
        curves[dataset] = {
            method: sorted((_published_cell(method, dataset, p, trials) for p in points),
                           key=lambda c: c.stat("after_acquisition_s").mean or 0.0)
            for method, points in methods.items()}
    return ResultSet(cells, curves, trials, "the paper (3 runs)")


def paper_dataset(published: Mapping[str, Any], dataset: str) -> str | None:
    """The paper dataset a run's dataset is compared with (synth_ycbv -> ycbv), None if none."""
    return published["counterparts"].get(dataset)


def paper_label(published: Mapping[str, Any], dataset: str) -> str:
    """"YCB-Video" or, for a stand-in, "YCB-Video (real data; this run: synth_ycbv)"; "none" without one."""
    real = paper_dataset(published, dataset)
    if real is None:
        return "none"
    name = published["datasets"][real]
    return name if real == dataset else f"{name} (real data; this run: {dataset})"
