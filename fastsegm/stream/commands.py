"""`fastsegm stream`: learn from a split delivered as a stream at a rate (argparse only at import)."""

from __future__ import annotations

import argparse


def _rate(text: str) -> float | None:
    if text in ("max", "inf"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected frames per second or 'max', got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"the rate must be > 0 frames per second, got {text!r}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    from fastsegm.cli_options import add_n_b, add_train_split, data_options, positive_int, torch_options

    parser = subparsers.add_parser(
        "stream", parents=[data_options(), torch_options()],
        help="learn protocol Ours from frames arriving at a rate, extracting while they arrive (Sec. VII)",
        description="Delivers the training split's frames at --rate frames per second from a reader thread; "
                    "the features are extracted while the frames arrive and the on-line modules are fitted "
                    "when the stream ends (docs/robot.md#stream-based-training). Writes OUT/model_stream.pt "
                    "with OUT/models.json, and OUT/stream.json: the time from the last frame to a ready model, "
                    "the extraction's frames per second, and whether (and from which frame) extraction fell "
                    "behind the rate.")
    parser.add_argument("--model", required=True, help="pre-trained model file (fastsegm pretrain)")
    parser.add_argument("--config", action="append", default=[], metavar="YAML",
                        help="method config (protocol ours' settings are used); repeat to merge")
    parser.add_argument("--seed", type=int, required=True, help="the trial's seed")
    parser.add_argument("--trial", type=int, default=0, help="0-based trial index (recorded)")
    add_train_split(parser, "training split file: the frames, in stream order", old=())
    parser.add_argument("--rate", type=_rate, required=True, metavar="FPS",
                        help="frames per second of the stream, or 'max' (as fast as frames are read)")
    parser.add_argument("--queue", type=positive_int, default=4, metavar="N",
                        help="frames the acquisition queue holds; a full queue is extraction falling behind "
                             "(default 4)")
    add_n_b(parser, "the Minibootstrap's n_B (default: the config's benchmark_n_B)", sweep=False)
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--run", help="the scale name recorded (micro, tiny, paper)")
    parser.add_argument("--method", default="ours_stream",
                        help="the method's name in the model's meta and timing rows (default ours_stream)")
    parser.add_argument("--variant", help="the variant recorded in the meta (the workflow: stream)")
    parser.add_argument("--head", help="the head recorded in the meta (the stream fits FALKON: falkon)")
    parser.set_defaults(func=run_stream_command)


def run_stream_command(args: argparse.Namespace) -> int:
    from fastsegm.determinism import configure_torch
    from fastsegm.progress import wanted
    from fastsegm.stream.run import run_stream

    configure_torch(args.threads, args.seed)
    summary = run_stream(args.model, args.dataset, args.root, args.train_split, args.config or None, args.seed,
                         args.out, rate=args.rate, n_B=args.n_b, queue_size=args.queue, trial=args.trial,
                         run=args.run, device=args.device, progress=wanted(args), method=args.method,
                         variant=args.variant, head=args.head)
    behind = (f"fell behind from frame {summary['behind_from']}" if summary["fell_behind"]
              else "kept up")
    print(f"{summary['frames']} frames at {summary['rate_fps'] or 'max'} FPS: extraction "
          f"{summary['extraction_fps']:.1f} FPS, {behind}; last frame to model "
          f"{summary['last_frame_to_model_s']:.2f} s")
    return 0
