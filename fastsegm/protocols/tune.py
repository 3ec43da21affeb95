"""`tune_protocol`: a head's parameters per module on the validation split (Sec. IV-A;
docs/method.md#tuning): sigma and lambda for FALKON, any head's own parameters with a grid
{name: values} (`fastsegm tune --grid top_k=5,10`; docs/heads.md#tuning-a-head).

Coordinate search over a small grid: the modules are tuned one after the other, in the order the
protocol fits them (RPN, detection, segmentation); for each, every point of the grid (the product
of the parameters' values) is
fitted on the training features with the other modules at their current values, predicted on
the validation split (the test-time path: `OnlinePredictor`, COCO results records) and scored
with `fastsegm.evaluation.evaluate` (VOC07 mAP). The module keeps the best value of its
selection metric (ties: the configured value when it ties for best, else the first in grid
order: `select_grid_point`) before the next module is tuned. One
extraction serves the whole search; a module whose inputs did not change is not refitted
(`ProtocolRunner` memo), so Ours refits only the module being tuned, while Serial re-extracts
its second pass whenever the On-line RPN changes.

Outputs: `tune.csv` (one row per grid point: module, its head, sigma and lambda (the values the
point used, empty for a head without them), `params` (the point as JSON), the four mAPs, whether
it was selected) and `best.yaml`, a method config fragment with the chosen values for this
dataset and protocol (a FALKON parameter at the module's level, another head's under its name),
which `fastsegm train --config` reads after the main config.
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.protocols.method_config import merge

log = logging.getLogger(__name__)

METRIC_KEYS = ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")
#: The metric that picks each module's values: a module is judged by what it outputs.
DEFAULT_SELECTION = {"rpn": "mAP50_bbox", "detection": "mAP50_bbox", "segmentation": "mAP50_segm"}
TUNE_COLUMNS = ("dataset", "method", "protocol", "n_B", "seed", "module", "head", "sigma", "lambda", "params",
                *METRIC_KEYS, "selection_metric", "selected")


def check_grid(values: Sequence[float], name: str) -> list[float]:
    """Distinct positive grid values in the given order. Raises ValueError otherwise."""
    grid = []
    for value in values:
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
            raise ValueError(f"tune: {name} grid values must be positive numbers, got {value!r}")
        if float(value) not in grid:
            grid.append(float(value))
    if not grid:
        raise ValueError(f"tune: the {name} grid is empty")
    return grid


def check_param_grid(grid: Mapping[str, Sequence[Any]]) -> dict[str, list[Any]]:
    """Distinct values per parameter, in the given order. Raises ValueError for an empty grid."""
    checked: dict[str, list[Any]] = {}
    for name, values in grid.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"tune: grid parameter names must be non-empty strings, got {name!r}")
        distinct = []
        for value in values:
            if value not in distinct:
                distinct.append(value)
        if not distinct:
            raise ValueError(f"tune: the {name} grid is empty")
        checked[name] = distinct
    if not checked:
        raise ValueError("tune: the grid is empty (give --sigma and --lambda, or --grid NAME=V,V,...)")
    return checked


def select_grid_point(scored: Sequence[tuple[Any, ...]], configured: tuple[Any, ...]) -> int:
    """The index of the best point of `scored`, tuples (*values, score) in grid order. Ties go to
    the configured values when they are among the best (the validation split gives no reason to
    move away from them: a saturated split, where every point scores 100, must not pick the grid's
    first value), else to the first of the best in grid order."""
    top = max(point[-1] for point in scored)
    best = [i for i, point in enumerate(scored) if point[-1] == top]
    for i in best:
        if tuple(scored[i][:-1]) == tuple(configured):
            return i
    return best[0]


def point_overrides(module_config: Mapping[str, Any], point: Mapping[str, Any], module: str) -> dict[str, Any]:
    """A grid point as a module's heads settings: FALKON's parameters at the module's level,
    another head's under its name. Raises ValueError naming a parameter the head does not have."""
    from fastsegm.heads.registry import FALKON_PARAMETERS, classifier_spec

    head = module_config["classifier"]
    spec = classifier_spec(head)
    known = FALKON_PARAMETERS if spec.flat else tuple(spec.parameters)
    unknown = sorted(set(point) - set(known))
    if unknown:
        raise ValueError(f"tune: {module}'s head {head!r} has no parameter(s) {unknown}; its parameters "
                         f"are {sorted(known)}")
    if spec.flat:
        return dict(point)
    # Checked by the head now rather than when the first point is fitted.
    spec.resolve_params({**dict(module_config.get(head) or {}), **point}, f"tune: {module}")
    return {head: dict(point)}


def configured_point(module_config: Mapping[str, Any], names: Sequence[str]) -> tuple[Any, ...]:
    """The module's configured values of the grid's parameters (ties keep them)."""
    from fastsegm.heads.registry import classifier_spec

    head = module_config["classifier"]
    values = module_config if classifier_spec(head).flat else (module_config.get(head) or {})
    return tuple(values.get(name) for name in names)


def _score(runner: Any, n_B: int, overrides: Mapping[str, Any], memo: dict, validation: Any,
           ground_truth: Mapping[str, Any], batch_size: int, workers: int = 0) -> dict[str, float]:
    from fastsegm.baselines.validation import predict_records
    from fastsegm.evaluation import evaluate
    from fastsegm.heads import OnlinePredictor

    result = runner.run_n_B(n_B, overrides, memo)
    modules = runner.online_modules(result, overrides)
    predictor = OnlinePredictor(runner.model, runner.taps, modules,
                                use_online_rpn=runner.protocol.test_proposals == "online")
    device = next(runner.model.parameters()).device
    records = predict_records(predictor, validation, device, batch_size, progress=False, workers=workers)
    # Selection compares the mAPs only: no intervals (they cost about a third of the scoring).
    metrics = evaluate(ground_truth, records, coco=False, progress=False,
                       bootstrap=0)
    return {key: float(metrics[key]) for key in METRIC_KEYS}


def write_best(path: str | os.PathLike, dataset: str, protocol: str, best: Mapping[str, Any],
               note: str) -> None:
    """Write the chosen values as a method config fragment (YAML, atomically)."""
    import yaml

    from fastsegm.atomic import write_text

    fragment = {"datasets": {dataset: {protocol: {"heads": {m: dict(v) for m, v in best.items()}}}}}
    write_text(path, f"# {note}\n" + yaml.safe_dump(fragment, sort_keys=False))


def tune_protocol(protocol: Any, pretrained_path: str | os.PathLike, dataset: str, root: str | os.PathLike,
                  train_split: str | os.PathLike, val_split: str | os.PathLike, config: Any, seed: int,
                  n_B: int | None, sigmas: Sequence[float] | None, lambdas: Sequence[float] | None,
                  out_dir: str | os.PathLike, *, modules: Sequence[str] | None = None,
                  selection: Mapping[str, str] | None = None, device: Any = None, progress: bool = True,
                  batch_size: int = 1, method: str | None = None, grid: Mapping[str, Sequence[Any]] | None = None,
                  head: str | None = None, workers: int = 0, val_images: int | None = None) -> dict[str, Any]:
    """Cross-validate the head parameters of each module of `protocol` on `val_split`.

    protocol / pretrained_path / dataset / root / train_split / config / seed: as for
    `train_protocol`. val_split: the validation list. n_B: the n_B to tune at (None: the config's
    benchmark_n_B). sigmas / lambdas: FALKON's grid (None: not searched); grid: more parameters ->
    values, of each tuned module's head (its own, or FALKON's); the grid is the product of them
    all, shared by the modules. head: the classifier of every module (default: the settings').
    modules: which modules to
    tune (default: all the protocol fits). selection: module -> metric (DEFAULT_SELECTION).
    method: the method's name in the workflow's methods table, recorded in tune.csv (default:
    the protocol's name). workers: processes decoding the images ahead (the feature pass and
    each validation pass; 0: none). val_images: score every grid point on that many images evenly
    spaced over the validation split (None: all of them; a smaller set is a cheaper, noisier score).
    Writes out_dir/tune.csv and out_dir/best.yaml; features are cached under out_dir/cache.
    Returns {"best": module -> the chosen overrides, "rows": the CSV rows}.
    Raises FileNotFoundError / ValueError for bad inputs (unknown module or metric, bad grid, a
    parameter the module's head does not have).
    """
    from fastsegm.atomic import atomic_open
    from fastsegm.data import open_split
    from fastsegm.data.coco_writers import gt_document
    from fastsegm.data.subset import evenly_spaced
    from fastsegm.heads.registry import classifier_spec
    from fastsegm.protocols.train import apply_head, check_head, open_training_run

    full_grid: dict[str, list[Any]] = {}
    if sigmas is not None:
        full_grid["sigma"] = check_grid(sigmas, "sigma")
    if lambdas is not None:
        full_grid["lambda"] = check_grid(lambdas, "lambda")
    full_grid.update(check_param_grid(grid) if grid else {})
    full_grid = check_param_grid(full_grid)
    if head is not None:
        check_head(head)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not Path(val_split).is_file():
        raise FileNotFoundError(f"validation split file {val_split} does not exist")
    runner, context = open_training_run(protocol, pretrained_path, dataset, root, train_split, config, seed,
                                        out_dir / "cache", device=device, progress=progress, workers=workers)
    protocol, settings = context["protocol"], apply_head(context["settings"], head)
    fitted = protocol.fitted_modules
    modules = list(fitted if modules is None else modules)
    unknown = [m for m in modules if m not in fitted]
    if unknown or not modules:
        raise ValueError(f"tune: protocol {protocol.name!r} fits {list(fitted)}; cannot tune {modules}")
    selection = {**DEFAULT_SELECTION, **dict(selection or {})}
    bad = {m: selection[m] for m in modules if selection[m] not in METRIC_KEYS}
    if bad:
        raise ValueError(f"tune: selection metrics {bad} are not among {METRIC_KEYS}")
    names = list(full_grid)
    points = [dict(zip(names, values)) for values in itertools.product(*full_grid.values())]
    for module in modules:  # a parameter a head lacks fails before any extraction
        point_overrides(settings["heads"][module], points[0], module)
    n_B = int(settings["benchmark_n_B"] if n_B is None else n_B)
    runner.run_shared(n_B)
    validation = evenly_spaced(open_split(dataset, root, val_split, train=False, progress=progress), val_images)
    ground_truth = gt_document(validation, progress=False)

    memo: dict[str, Any] = {}
    best: dict[str, dict[str, Any]] = {}
    rows: list[dict[str, Any]] = []
    for module in [m for m in fitted if m in modules]:
        metric, module_config = selection[module], settings["heads"][module]
        flat = classifier_spec(module_config["classifier"]).flat
        scored = []
        for point in points:
            change = point_overrides(module_config, point, module)
            scores = _score(runner, n_B, merge(best, {module: change}), memo, validation, ground_truth, batch_size,
                            workers)
            scored.append((point, change, scores))
            log.info("tune %s %s %s: %s -> %s", protocol.name, dataset, module,
                     ", ".join(f"{k} {v}" for k, v in point.items()),
                     ", ".join(f"{k} {v:.1f}" for k, v in scores.items()))
        chosen = select_grid_point([(*p.values(), sc[metric]) for p, _, sc in scored],
                                   configured_point(module_config, names))
        best[module] = scored[chosen][1]
        for index, (point, change, scores) in enumerate(scored):
            used = merge(module_config, change)
            rows.append({"dataset": dataset, "method": method or protocol.name, "protocol": protocol.name,
                         "n_B": n_B, "seed": seed, "module": module, "head": module_config["classifier"],
                         # sigma / lambda: the values the point ran with, when its head has them.
                         "sigma": used["sigma"] if flat else "", "lambda": used["lambda"] if flat else "",
                         "params": json.dumps(point, sort_keys=True), **scores,
                         "selection_metric": metric, "selected": index == chosen})
    with atomic_open(out_dir / "tune.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=TUNE_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    write_best(out_dir / "best.yaml", dataset, protocol.name, best,
               f"fastsegm tune: {protocol.name} on {dataset}, n_B={n_B}, seed={seed}, validation split "
               f"{val_split}; grid " + " x ".join(f"{k} {v}" for k, v in full_grid.items()) + "; see tune.csv")
    return {"best": best, "rows": rows}
