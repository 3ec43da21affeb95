"""`fastsegm evaluate`: score a COCO results file against COCO ground truth, write METRICS.json."""

from __future__ import annotations

import argparse
import json
from typing import Any

#: Accepted spellings of a boolean meta value.
_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="VOC07 mAP50/70 (boxes, masks) + COCO AP cross-check -> METRICS.json",
        description="Score COCO results (bbox, score, segmentation RLE) against COCO instances "
                    "ground truth: PASCAL VOC 2007 11-point mAP at IoU 0.5 and 0.7 for boxes and "
                    "masks, per class, and pycocotools' COCO AP at the same thresholds.")
    parser.add_argument("--gt", required=True, help="ground truth, COCO instances JSON")
    parser.add_argument("--pred", required=True, help="predictions, COCO results JSON")
    parser.add_argument("--out", required=True, help="METRICS.json to write (atomically)")
    parser.add_argument("--box-convention", default="continuous",
                        choices=("continuous", "voc", "authors"),
                        help="box IoU convention: continuous (default), voc (+1 pixel on x2, y2 "
                             "once) or authors (+1 twice, as the authors' evaluator)")
    parser.add_argument("--meta-json", metavar="FILE",
                        help="JSON object of RunMeta fields (run, dataset, method, variant, trial, "
                             "seed, n_B, budget_s, shuffle) to store as `meta`")
    parser.add_argument("--meta", action="append", default=[], metavar="KEY=VALUE",
                        help="one RunMeta field (repeatable; overrides --meta-json); 'null' = unknown")
    parser.add_argument("--no-coco", action="store_true",
                        help="skip the pycocotools cross-check (`coco` is null)")
    parser.set_defaults(func=run_evaluate)


def run_evaluate(args: argparse.Namespace) -> int:
    from fastsegm.atomic import write_json
    from fastsegm.data.json_files import read_json
    from fastsegm.evaluation.evaluate import evaluate

    meta: dict[str, Any] = {}
    if args.meta_json:
        meta_file = read_json(args.meta_json, "meta file")
        if not isinstance(meta_file, dict):
            raise ValueError(f"{args.meta_json}: expected a JSON object of RunMeta fields")
        meta.update(meta_file)
    for item in args.meta:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--meta {item!r}: expected KEY=VALUE")
        meta[key.strip()] = parse_meta_value(key.strip(), value.strip())
    metrics = evaluate(args.gt, args.pred, box_convention=args.box_convention,
                       meta=check_meta(meta), coco=not args.no_coco,
                       progress=not getattr(args, "quiet", False))
    write_json(args.out, metrics)
    print(json.dumps({key: round(metrics[key], 2) for key in
                      ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")}))
    return 0


def parse_meta_value(key: str, text: str) -> Any:
    """A `--meta KEY=VALUE` value in the type of RunMeta's field `key` ('null'/'none' -> None).

    Raises ValueError for an unknown field or a value of the wrong type.
    """
    kind = _field_types().get(key)
    if kind is None:
        raise ValueError(f"--meta {key}: unknown field; expected one of {sorted(_field_types())}")
    if text.lower() in ("null", "none", ""):
        return None
    try:
        if kind is bool:
            if text.lower() not in _TRUE + _FALSE:
                raise ValueError(text)
            return text.lower() in _TRUE
        return kind(text)
    except ValueError:
        raise ValueError(f"--meta {key}={text}: expected {kind.__name__}") from None


def check_meta(meta: dict[str, Any]) -> dict[str, Any]:
    """Check that meta holds only RunMeta fields with values of their type (or None)."""
    types = _field_types()
    for key, value in meta.items():
        kind = types.get(key)
        if kind is None:
            raise ValueError(f"meta field {key!r} is not a RunMeta field; expected one of "
                             f"{sorted(types)}")
        if kind is bool:
            ok = value is None or isinstance(value, bool)
        else:
            number_ok = kind is float and isinstance(value, int)  # JSON may write 600.0 as 600
            ok = value is None or ((isinstance(value, kind) or number_ok)
                                   and not isinstance(value, bool))
        if not ok:
            raise ValueError(f"meta field {key!r}: expected {kind.__name__} or null, got {value!r}")
    return meta


def _field_types() -> dict[str, type]:
    """RunMeta field name -> its Python type (the X of `X | None`)."""
    import dataclasses
    import typing

    from fastsegm.provenance import RunMeta

    hints = typing.get_type_hints(RunMeta)
    return {field.name: next(t for t in typing.get_args(hints[field.name]) if t is not type(None))
            for field in dataclasses.fields(RunMeta)}
