"""How the numbers were scored: what a metrics file carries beside its four mAPs.

`fastsegm evaluate` writes the AP and box conventions, a bootstrap interval over test images for
each mAP and the pycocotools cross-check (docs/evaluation.md). The report reads them from a metrics
JSON (`from_metrics_json`) or from a results.csv row (`from_results_row`) into the same flat,
checked fields: `mAP50_segm_ci_low` / `_ci_high` etc. (percent), `coco_AP50_bbox` etc. (percent),
and an `evaluation` dict {ap_convention, box_convention, ci_resamples, ci_seed, ci_level,
ci_unit}. Every one is optional (files written before they existed, or scored with --no-coco /
--bootstrap 0) and then None; a value that is there but malformed raises ValueError naming the file and the field.
`conventions_text` states, for the report, which conventions its numbers use.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any, Iterable, Mapping

from fastsegm.evaluation.bootstrap import UNITS
from fastsegm.evaluation.box_iou import BOX_CONVENTIONS
from fastsegm.evaluation.voc_ap import AP_CONVENTIONS
from fastsegm.reporting.collect import METRIC_KEYS, checked_percent

#: Bootstrap interval bounds of each mAP, as results.csv columns and Cell values.
CI_KEYS = tuple(f"{key}_ci_{side}" for key in METRIC_KEYS for side in ("low", "high"))
#: The pycocotools cross-check, as results.csv columns and Cell values (mAP50_bbox -> coco_AP50_bbox).
COCO_KEYS = tuple(f"coco_{key[1:]}" for key in METRIC_KEYS)
#: How fast the model predicted: test images per second, from its prediction speed file (not from
#: the metrics file: `fastsegm tabulate --speeds`, `fastsegm.evaluation.prediction_speed`).
SPEED_KEYS = ("predict_fps",)
#: A stream run's measurements (`fastsegm tabulate --streams`, from its stream.json): the rate
#: (empty for "as fast as read"), the extraction's frames per second, 1 when extraction kept up
#: with the rate (0 when it fell behind), and the seconds from the last frame to a ready model.
STREAM_KEYS = ("stream_rate_fps", "stream_extraction_fps", "stream_kept_up", "last_frame_to_model_s")
#: Every optional number a results row adds to the four mAPs.
EXTRA_KEYS = CI_KEYS + COCO_KEYS + SPEED_KEYS + STREAM_KEYS
#: How a file was scored (results.csv columns; `record["evaluation"]`).
EVALUATION_FIELDS = ("ap_convention", "box_convention", "ci_resamples", "ci_seed", "ci_level", "ci_unit")


def _percent_or_none(value: Any, where: str) -> float | None:
    if value is None or value == "":
        return None
    return checked_percent(value, where)


def _interval(low: float | None, high: float | None, where: str) -> tuple[float | None, float | None]:
    if (low is None) != (high is None):
        raise ValueError(f"{where}: an interval needs both bounds, got low = {low!r}, high = {high!r}")
    if low is not None and low > high:
        raise ValueError(f"{where}: interval [{low}, {high}] has its low bound above its high bound")
    return low, high


def _choice(value: Any, choices: Iterable[str], where: str) -> str | None:
    if value is None or value == "":
        return None
    if value not in tuple(choices):
        raise ValueError(f"{where} = {value!r}: expected one of {list(choices)} or empty")
    return str(value)


def _number(value: Any) -> float | None:
    """A cell read as a number: None when empty, NaN when it is not a number (bools included)."""
    if value is None or value == "":
        return None
    if isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _rate(value: Any, where: str) -> float | None:
    number = _number(value)
    if number is not None and not (math.isfinite(number) and number >= 0):
        raise ValueError(f"{where} = {value!r}: expected a finite number >= 0 (images per second)")
    return number


def _count(value: Any, where: str) -> int | None:
    number = _number(value)
    if number is not None and not (number.is_integer() and number >= 0):
        raise ValueError(f"{where} = {value!r}: expected an integer >= 0")
    return None if number is None else int(number)


def _level(value: Any, where: str) -> float | None:
    number = _number(value)
    if number is not None and not 0.0 < number < 1.0:
        raise ValueError(f"{where} = {value!r}: expected a coverage between 0 and 1 (e.g. 0.95)")
    return number


def from_metrics_json(data: Mapping[str, Any], path: str) -> dict[str, Any]:
    """The optional fields of one metrics JSON: CI_KEYS, COCO_KEYS and `evaluation` (SPEED_KEYS and
    STREAM_KEYS come from the speed and stream files). Raises ValueError naming `path` and the field for a malformed `coco`,
    `bootstrap` or convention."""
    out: dict[str, Any] = {}
    coco = data.get("coco")
    if coco is not None and not isinstance(coco, Mapping):
        raise ValueError(f"{path}: coco = {coco!r}: expected an object of APs or null")
    for key, column in zip(METRIC_KEYS, COCO_KEYS):
        out[column] = _percent_or_none((coco or {}).get(key[1:]), f"{path}: coco.{key[1:]}")
    boot = data.get("bootstrap")
    if boot is not None and not (isinstance(boot, Mapping) and isinstance(boot.get("intervals"), Mapping)):
        raise ValueError(f"{path}: bootstrap = {str(boot)[:80]}: expected an object with 'intervals' or null")
    intervals = (boot or {}).get("intervals") or {}
    for key in METRIC_KEYS:
        where = f"{path}: bootstrap.intervals.{key}"
        bounds = intervals.get(key)
        if bounds is None:
            low = high = None
        elif isinstance(bounds, (list, tuple)) and len(bounds) == 2:
            low, high = (_percent_or_none(b, where) for b in bounds)
        else:
            raise ValueError(f"{where} = {bounds!r}: expected [low, high] (percent) or null")
        out[f"{key}_ci_low"], out[f"{key}_ci_high"] = _interval(low, high, where)
    out["evaluation"] = {
        "ap_convention": _choice(data.get("ap_convention"), AP_CONVENTIONS, f"{path}: ap_convention"),
        "box_convention": _choice(data.get("box_convention"), BOX_CONVENTIONS, f"{path}: box_convention"),
        "ci_resamples": _count((boot or {}).get("resamples"), f"{path}: bootstrap.resamples"),
        "ci_seed": _count((boot or {}).get("seed"), f"{path}: bootstrap.seed"),
        "ci_level": _level((boot or {}).get("level"), f"{path}: bootstrap.level"),
        # Files written before the unit was recorded redrew images.
        "ci_unit": _choice((boot or {}).get("unit", "image" if boot else None), UNITS,
                           f"{path}: bootstrap.unit")}
    return out


def from_results_row(row: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The optional fields of one results.csv row (a column the table lacks is None). Raises
    ValueError naming `where` (FILE:LINE) and the column for a bad cell."""
    out: dict[str, Any] = {}
    for column in COCO_KEYS:
        out[column] = _percent_or_none(row.get(column), f"{where}: {column}")
    for key in METRIC_KEYS:
        low = _percent_or_none(row.get(f"{key}_ci_low"), f"{where}: {key}_ci_low")
        high = _percent_or_none(row.get(f"{key}_ci_high"), f"{where}: {key}_ci_high")
        out[f"{key}_ci_low"], out[f"{key}_ci_high"] = _interval(low, high, f"{where}: {key}_ci_low/high")
    for key in SPEED_KEYS + STREAM_KEYS:
        out[key] = _rate(row.get(key), f"{where}: {key}")
    out["evaluation"] = {
        "ap_convention": _choice(row.get("ap_convention"), AP_CONVENTIONS, f"{where}: ap_convention"),
        "box_convention": _choice(row.get("box_convention"), BOX_CONVENTIONS, f"{where}: box_convention"),
        "ci_resamples": _count(row.get("ci_resamples"), f"{where}: ci_resamples"),
        "ci_seed": _count(row.get("ci_seed"), f"{where}: ci_seed"),
        "ci_level": _level(row.get("ci_level"), f"{where}: ci_level"),
        "ci_unit": _choice(row.get("ci_unit"), UNITS, f"{where}: ci_unit")}
    return out


def _tally(values: Iterable[Any], unit: str = "") -> str:
    counts = Counter("not recorded" if v is None else f"{v:g}{unit}" if isinstance(v, float) else str(v)
                     for v in values)
    if len(counts) == 1:
        return next(iter(counts))
    return "**mixed**: " + ", ".join(f"{value} ({n} file{'s' if n != 1 else ''})"
                                     for value, n in sorted(counts.items()))


def conventions_text(records: list[Mapping[str, Any]]) -> list[str]:
    """Report lines stating the scoring conventions of `records` (metrics records with an
    `evaluation` dict); a convention the files disagree on is printed as mixed, with counts."""
    evaluation = [r.get("evaluation") or {} for r in records]
    has_coco = [any(r.get(k) is not None for k in COCO_KEYS) for r in records]
    level = _tally(e.get("ci_level") for e in evaluation)
    return [
        "- scoring (docs/evaluation.md): PASCAL VOC 2007 11-point mAP; AP convention "
        f"{_tally(e.get('ap_convention') for e in evaluation)} (devkit: recall against the float thresholds "
        "of np.arange(0, 1.1, 0.1); exact: recall >= k/10 in integers; authors: the authors' evaluator bit "
        f"for bit); box IoU convention {_tally(e.get('box_convention') for e in evaluation)}",
        "- intervals: [low, high] beside a mean is a percentile bootstrap interval over the test set, "
        f"redrawing {_tally(e.get('ci_unit') for e in evaluation)} units (image: test images one by one; "
        "sequence: whole videos, whose frames err together; coverage "
        f"{level}, {_tally(e.get('ci_resamples') for e in evaluation)} resamples, seed "
        f"{_tally(e.get('ci_seed') for e in evaluation)}); over several trials, the mean of the trials' bounds",
        f"- COCO cross-check: pycocotools' AP at IoU 0.5 / 0.7 (101 recall points, continuous boxes) in the "
        f"all-methods tables; present in {sum(has_coco)} of {len(records)} files",
    ]
