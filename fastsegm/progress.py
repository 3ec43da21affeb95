"""Progress bars on a terminal; one log line per stage everywhere else.

Every progress bar of the package is `fastsegm.progress.tqdm`, a drop-in for `tqdm.tqdm`:

- on a terminal (stderr is a TTY) it draws the usual bar;
- elsewhere (a Snakemake or SLURM log file, a pipe) it draws nothing, and a *stage* bar logs
  one INFO line when it closes: `extract: 40 img in 12.3 s (3.25 img/s)`. A bar is a stage
  unless it is transient (`leave=False`, e.g. the kernel blocks of one fit); `stage=True` /
  `stage=False` overrides that;
- `disable=True` (the caller wants no progress: `fastsegm -q`, a nested call) draws and logs
  nothing; `disable=False` and tqdm's `disable=None` both mean "progress wanted".

`TQDM_DISABLE=1` in the environment (set by `fastsegm -q`) turns off both. The CLI steps decide
whether progress is wanted with `wanted(args)`.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from typing import Any, Iterable, Iterator

from tqdm.auto import tqdm as _tqdm

log = logging.getLogger("fastsegm.progress")


def disabled_by_environment() -> bool:
    """TQDM_DISABLE set to a true value (`fastsegm -q` sets it)."""
    return os.environ.get("TQDM_DISABLE", "").strip().lower() in ("1", "true", "yes", "on")


def on_terminal(stream: Any = None) -> bool:
    """Whether `stream` (default: stderr, where the bars go) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def wanted(args: Any = None) -> bool:
    """Whether a step shows progress at all: not `-q` (args.quiet) and not TQDM_DISABLE. Where it
    goes (a bar or a log line) is the bar's business."""
    return not getattr(args, "quiet", False) and not disabled_by_environment()


def _number(value: float) -> str:
    return f"{value:d}" if isinstance(value, int) else f"{value:.6g}"


def _rate(value: float) -> str:
    return f"{value:.0f}" if value >= 100 else f"{value:.1f}" if value >= 10 else f"{value:.2f}"


class tqdm(_tqdm):  # noqa: N801 - the drop-in keeps tqdm's name
    """`tqdm.tqdm` that draws only on a terminal and logs a stage line elsewhere (module doc).

    Takes tqdm's keyword arguments (the iterable may be positional) plus `stage`.
    """

    def __init__(self, iterable: Iterable | None = None, *, disable: bool | None = False,
                 stage: bool | None = None, **kwargs: Any) -> None:
        wanted_here = disable is not True and not disabled_by_environment()
        terminal = on_terminal(kwargs.get("file"))
        if stage is None:
            stage = bool(kwargs.get("leave", True))
        started = time.perf_counter()
        super().__init__(iterable, disable=not (wanted_here and terminal), **kwargs)
        total = kwargs.get("total")
        if total is None and iterable is not None:
            try:
                total = len(iterable)  # type: ignore[arg-type]
            except (TypeError, AttributeError):
                total = None
        self._fs_desc = kwargs.get("desc") or "progress"
        self._fs_unit = kwargs.get("unit", "it")
        self._fs_total = total
        self._fs_initial = kwargs.get("initial", 0) or 0
        self._fs_count = self._fs_initial
        self._fs_started = started
        self._fs_logged = False
        # Set last: update / close before this point (a failed __init__) log nothing.
        self._fs_line = wanted_here and not terminal and stage

    def update(self, n: float | None = 1) -> bool | None:
        if getattr(self, "_fs_line", False) and n is not None:
            self._fs_count += n
        return super().update(n)

    def __iter__(self) -> Iterator:
        if not getattr(self, "_fs_line", False):
            yield from super().__iter__()
            return
        try:
            for item in self.iterable:
                self._fs_count += 1
                yield item
        finally:
            self.close()

    def stage_line(self) -> str:
        """The log line of this stage so far: `DESC: COUNT[/TOTAL] UNIT in S s (RATE UNIT/s)`."""
        seconds = time.perf_counter() - self._fs_started
        done = self._fs_count
        total = self._fs_total
        count = _number(done) if total is None or done == total else f"{_number(done)}/{_number(total)}"
        text = f"{self._fs_desc}: {count} {self._fs_unit} in {seconds:.1f} s"
        worked = done - self._fs_initial
        if worked and seconds > 0:
            text += f" ({_rate(worked / seconds)} {self._fs_unit}/s)"
        if self._fs_initial:
            text += f", resumed at {_number(self._fs_initial)}"
        return text

    def close(self) -> None:
        if getattr(self, "_fs_line", False) and not self._fs_logged:
            self._fs_logged = True
            log.info("%s", self.stage_line())
        super().close()
