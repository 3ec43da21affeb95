"""`fastsegm <step>`: one subcommand per workflow step, each a thin shell over a package function.

Each subpackage that offers steps has a `commands.py` with `register(subparsers)`; it adds its
subparsers and sets `func` on them. Command modules import only argparse at module level (the
heavy imports happen inside the handlers), so `fastsegm --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

#: Modules that register subcommands, in the order of the data flow.
COMMAND_MODULES: tuple[str, ...] = (
    "fastsegm.data.commands",
    "fastsegm.data.synth.commands",
    "fastsegm.models.commands",
    "fastsegm.features.commands",
    "fastsegm.bench_kernels_commands",
    "fastsegm.protocols.commands",
    "fastsegm.baselines.commands",
    "fastsegm.predict_commands",
    "fastsegm.evaluation.commands",
    "fastsegm.reporting.commands",
    "fastsegm.workflow_commands",
)


class UserError(Exception):
    """An error caused by the user's input (a bad file, a wrong argument): printed without traceback."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fastsegm", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    parser.add_argument("-q", "--quiet", action="store_true", help="log warnings only, no progress bars")
    subparsers = parser.add_subparsers(dest="command", metavar="STEP", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.DEBUG if args.verbose else logging.WARNING if args.quiet else logging.INFO
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if args.quiet:
        import os

        os.environ.setdefault("TQDM_DISABLE", "1")
    try:
        result = args.func(args)
    except (UserError, FileNotFoundError, ValueError) as exc:
        # Data and argument errors already name the file and the problem: no traceback needed.
        if args.verbose:
            raise
        print(f"fastsegm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
