"""`fastsegm evaluate`: score COCO results against COCO ground truth, write METRICS.json.

Two modes: one file (`--pred PRED.json --out METRICS.json [--meta-json FILE]`), or every model of a
training folder (`--models models.json --pred-dir DIR --out-dir DIR`: metrics/{name}.json per model,
meta from the index, ground truth read once; see `fastsegm.evaluation.folder`). What the numbers
and the conventions mean: docs/evaluation.md.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

#: Accepted spellings of a boolean meta value.
_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")
#: Spelled out rather than imported, so that building the parser imports no numerical library
#: (a test checks they equal voc_ap.AP_CONVENTIONS, box_iou.BOX_CONVENTIONS and bootstrap's defaults).
AP_CHOICES = ("devkit", "exact", "authors")
BOX_CHOICES = ("continuous", "voc", "authors")
BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, BOOTSTRAP_UNITS = 1000, 0, ("image", "sequence")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="VOC07 mAP50/70 (boxes, masks) + COCO AP cross-check -> METRICS.json (one file or a folder)",
        description="Score COCO results (bbox, score, segmentation RLE) against COCO instances "
                    "ground truth: PASCAL VOC 2007 11-point mAP at IoU 0.5 and 0.7 for boxes and "
                    "masks, per class, and pycocotools' COCO AP at the same thresholds.")
    parser.add_argument("--gt", required=True, help="ground truth, COCO instances JSON")
    parser.add_argument("--pred", help="predictions, COCO results JSON (one-file mode)")
    parser.add_argument("--out", help="METRICS.json to write (atomically; one-file mode)")
    parser.add_argument("--models", metavar="MODELS_JSON",
                        help="folder mode: a training folder's models/models.json; scores "
                             "PRED_DIR/{name}.json of each model it lists into OUT_DIR/{name}.json, "
                             "with the model's meta from the index")
    parser.add_argument("--pred-dir", help="folder mode: the folder of the predictions")
    parser.add_argument("--out-dir", help="folder mode: the folder of the metrics files to write")
    parser.add_argument("--ap-convention", default="devkit", choices=AP_CHOICES,
                        help="11-point AP arithmetic: devkit (default; recall against the float "
                             "thresholds np.arange(0, 1.1, 0.1), as the VOC devkit's Python ports), "
                             "exact (recall >= k/10 in integers) or authors (the authors' chainercv "
                             "evaluator bit for bit: its tie order and float32 IoUs; implies "
                             "--box-convention authors); see docs/evaluation.md")
    parser.add_argument("--box-convention", default=None, choices=BOX_CHOICES,
                        help="box IoU convention: continuous (default), voc (+1 pixel on x2, y2 "
                             "once) or authors (+1 twice, as the authors' evaluator; the default "
                             "and only choice with --ap-convention authors)")
    parser.add_argument("--bootstrap", type=int, default=BOOTSTRAP_RESAMPLES, metavar="N",
                        help=f"resamples of the test images for the 95%% interval of each mAP "
                             f"(default {BOOTSTRAP_RESAMPLES}; 0: no intervals, `bootstrap` is null)")
    parser.add_argument("--bootstrap-seed", type=int, default=BOOTSTRAP_SEED, metavar="SEED",
                        help=f"seed of the bootstrap's resamples (default {BOOTSTRAP_SEED})")
    parser.add_argument("--bootstrap-unit", default="image", choices=BOOTSTRAP_UNITS,
                        help="what a resample redraws: image (default) or sequence (whole videos: the "
                             "BOP scene or HO-3D sequence each image of the ground truth names; "
                             "frames of one video err together, docs/evaluation.md)")
    parser.add_argument("--meta-json", metavar="FILE",
                        help="JSON object of RunMeta fields (run, dataset, method, head, variant, "
                             "trial, seed, n_B, budget_s, shuffle) to store as `meta`")
    parser.add_argument("--meta", action="append", default=[], metavar="KEY=VALUE",
                        help="one RunMeta field (repeatable; overrides --meta-json); 'null' = unknown")
    parser.add_argument("--no-coco", action="store_true",
                        help="skip the pycocotools cross-check (`coco` is null)")
    parser.set_defaults(func=run_evaluate)


def _check_mode(args: argparse.Namespace) -> bool:
    """True for folder mode; raises ValueError when the options mix or miss a mode's arguments."""
    one_file = {"--pred": args.pred, "--out": args.out}
    folder = {"--models": args.models, "--pred-dir": args.pred_dir, "--out-dir": args.out_dir}
    if any(folder.values()):
        if any(one_file.values()) or args.meta_json or args.meta:
            raise ValueError("--models/--pred-dir/--out-dir (folder mode, meta from the index) do not mix "
                             "with --pred/--out/--meta-json/--meta (one-file mode)")
        absent = [k for k, v in folder.items() if not v]
        if absent:
            raise ValueError(f"folder mode needs --models, --pred-dir and --out-dir; missing {absent}")
        return True
    absent = [k for k, v in one_file.items() if not v]
    if absent:
        raise ValueError(f"give --pred and --out (one file) or --models, --pred-dir and --out-dir "
                         f"(a training folder); missing {absent}")
    return False


def _scoring(args: argparse.Namespace) -> dict[str, Any]:
    """The AP convention and bootstrap options; ValueError for a negative resample count (before
    anything is read)."""
    if args.bootstrap < 0:
        raise ValueError(f"--bootstrap {args.bootstrap}: expected a number of resamples >= 0")
    return {"ap_convention": args.ap_convention, "bootstrap": args.bootstrap,
            "bootstrap_seed": args.bootstrap_seed, "bootstrap_unit": args.bootstrap_unit}


def _summary(metrics: dict[str, Any]) -> dict[str, float]:
    return {key: round(metrics[key], 2) for key in ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm")}


def run_evaluate(args: argparse.Namespace) -> int:
    from fastsegm.progress import wanted

    if _check_mode(args):
        from fastsegm.evaluation.folder import evaluate_folder

        scored = evaluate_folder(args.gt, args.models, args.pred_dir, args.out_dir,
                                 box_convention=args.box_convention, coco=not args.no_coco,
                                 progress=wanted(args), **_scoring(args))
        print(json.dumps({name: _summary(metrics) for name, metrics in scored.items()}))
        return 0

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
                       progress=wanted(args), **_scoring(args))
    write_json(args.out, metrics)
    print(json.dumps(_summary(metrics)))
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
