"""Train times as the paper writes them ("1h 35m 42s") and back to seconds."""

from __future__ import annotations

import math
import re

_HMS = re.compile(r"^\s*(?:(?P<h>\d+)\s*h)?\s*(?:(?P<m>\d+)\s*m)?\s*(?:(?P<s>\d+(?:\.\d+)?)\s*s)?\s*$")


def parse_hms(text: str) -> float:
    """Seconds of a duration written as in the paper's tables, e.g. "1h 35m 42s" -> 5742.0.

    Raises ValueError when `text` is not of the form [Nh] [Nm] [N[.N]s] with at least one part.
    """
    match = _HMS.match(str(text))
    if match is None or not any(match.groupdict().values()):
        raise ValueError(f"duration {text!r} is not of the form '1h 35m 42s'")
    hours, minutes, seconds = (match.group(k) for k in ("h", "m", "s"))
    return int(hours or 0) * 3600.0 + int(minutes or 0) * 60.0 + float(seconds or 0.0)


def format_hms(seconds: float | None) -> str:
    """The paper's "1h 35m 42s" form of `seconds` (whole seconds; one decimal under a minute).

    None or NaN gives "—" (a cell with no data).
    """
    if seconds is None or (isinstance(seconds, float) and math.isnan(seconds)):
        return "—"
    if seconds < 0:
        raise ValueError(f"a duration cannot be negative, got {seconds}")
    if seconds < 60:
        return f"{seconds:.1f}s"
    total = int(round(seconds))
    hours, rest = divmod(total, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours}h {minutes}m {secs}s"
    return f"{minutes}m {secs}s"
